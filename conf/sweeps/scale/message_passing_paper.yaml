# @package _global_
# Fig. 12b's steps.
hydra:
  sweeper:
    params:
      train.piers.message_passing: 10,15,20,25,30
      seed: 0,1,2                # three seeds, as the tables (one at the tiny scale)
