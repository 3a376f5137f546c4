# @package _global_
# Table 2: Piers and Baselines I-III on the elastic beam. The grid's two undefined
# cells (Baseline I or the linear oracle with a Piers ablation) are skipped with a message;
# the linear oracle (conf/model/linear_oracle.yaml) is the floor every learned model must clear.
defaults:
  - override /data: elastic_beam
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      model: piers,baseline1,linear_oracle
      ablation: none,zero_hidden,no_force_loss
