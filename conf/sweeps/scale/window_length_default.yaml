# @package _global_
# Windows up to 100 steps within the default budget (1000 iterations of 32 windows).
hydra:
  sweeper:
    params:
      train.piers.window: 10,25,50,100
      seed: 0,1,2                # three seeds, as the tables (one at the tiny scale)
