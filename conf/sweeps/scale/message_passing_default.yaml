# @package _global_
# The cost per iteration grows with the steps: 10 takes about twice the default 5.
hydra:
  sweeper:
    params:
      train.piers.message_passing: 2,5,10
      seed: 0,1,2                # three seeds, as the tables (one at the tiny scale)
