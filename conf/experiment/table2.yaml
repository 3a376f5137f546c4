# @package _global_
# Table 2: Piers and Baselines I-III on the elastic beam. The grid's two undefined
# cells (Baseline I with a Piers ablation) are skipped with a message.
defaults:
  - override /data: elastic_beam
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      model: piers,baseline1
      ablation: none,zero_hidden,no_force_loss
