# @package _global_
hydra:
  sweeper:
    params:
      model: piers,baseline1
      train.max_steps: 6,12
