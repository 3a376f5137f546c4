# `python -m src.stability data=<scene> [scale=default]`: every trained model of the scene's
# table (results/runs/<scene>/<scale>/), rolled out on stress cases it never saw
# (conf/stability/<scene>.yaml) for twice the longest report horizon; the reference solver's
# own stability on the same cases beside it. Writes results/<scene>/stability[_<scale>].*.
defaults:
  - paths: default
  - data: elastic_beam
  - scale: default
  - data/scale: ${data}_${scale}
  - stability@cases: ${data}
  - _self_
  - override hydra/job_logging: stdout
  - override hydra/hydra_logging: none

horizon_factor: 2        # rollouts run this many times the longest table horizon
split: test              # the split whose seeds and trajectory count the stress cases reuse

hydra:
  run:
    dir: .
  output_subdir: null    # not a run: no run folder
