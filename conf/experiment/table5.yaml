# @package _global_
# Table 5: Piers and Baselines I-II on the elastic plate, beside the linear oracle. Baseline
# III (no force loss) is not defined on meshes: forces act in triangles, not along edges
# (paper Sec. 4.3).
defaults:
  - override /data: plate
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      model: piers,baseline1,linear_oracle
      ablation: none,zero_hidden
