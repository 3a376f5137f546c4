# @package _global_
# Fig. 12a's lengths (the trajectories' 2002 steps hold 1500-step windows).
hydra:
  sweeper:
    params:
      train.piers.window: 100,250,500,1000,1500
      seed: 0,1,2                # three seeds, as the tables (one at the tiny scale)
