# @package _global_
hydra:
  sweeper:
    params:
      model: piers,baseline1
      ablation: none,zero_hidden,no_force_loss
      seed: 0,1,2                # three seeds, as the tables (one at the tiny scale)
