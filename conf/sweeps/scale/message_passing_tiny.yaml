# @package _global_
hydra:
  sweeper:
    params:
      train.piers.message_passing: 1,2
