# @package _global_
# Where a study's runs go: results/runs/sweeps/<sweep>/<scene>/<scale>/<swept values>/seed<seed>/,
# apart from the table runs, so `python -m src.report` aggregates each study on its own.
# The setting's folder name holds the swept values but the seed (src/run.py swept_dirname), not
# other overrides; each seed of a setting has its own folder inside it.
hydra:
  mode: MULTIRUN
  sweep:
    dir: ${paths.results_dir}/runs/sweeps/${hydra.runtime.choices.sweeps}
    subdir: ${data.name}/${scale.name}/${swept:${hydra.overrides.task},${hydra.sweeper.params}}/seed${seed}
