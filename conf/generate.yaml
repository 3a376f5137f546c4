# `python -m src.generate data=<scene> scale=<tiny|default|paper>`: make a scene's data sets.
defaults:
  - paths
  - data: elastic_beam
  - scale: default
  - scale/${data}/${scale}        # the scene's sizes at this scale
  - _self_
  - override hydra/job_logging: stdout
  - override hydra/hydra_logging: none

splits: all    # or a list such as [train, test]
force: false   # regenerate even when a valid file for this config exists

hydra:
  run:
    dir: .
  output_subdir: null   # generation is not a run: no run folder
