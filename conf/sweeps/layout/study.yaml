# @package _global_
# Where a study's runs go: results/runs/sweeps/<sweep>/<scene>/<scale>/<swept values>/,
# apart from the table runs, so `python -m src.report` aggregates each study on its own.
# The folder name holds the swept values only (src/run.py swept_dirname), not other overrides.
hydra:
  mode: MULTIRUN
  sweep:
    dir: ${paths.results_dir}/runs/sweeps/${hydra.runtime.choices.sweeps}
    subdir: ${data.name}/${scale.name}/${swept:${hydra.overrides.task},${hydra.sweeper.params}}
