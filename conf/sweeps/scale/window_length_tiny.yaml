# @package _global_
hydra:
  sweeper:
    params:
      train.piers.window: 5,10
