# @package _global_
hydra:
  sweeper:
    params:
      model: piers,baseline1
      ablation: none,zero_hidden,no_force_loss
