# @package _global_
# Table 3: Piers and Baselines I-III on the elastoplastic beam. The grid's two undefined
# cells (Baseline I with a Piers ablation) are skipped with a message.
defaults:
  - override /data: elastoplastic_beam
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      model: piers,baseline1
      ablation: none,zero_hidden,no_force_loss
