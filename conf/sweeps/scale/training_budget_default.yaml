# @package _global_
# The default budget and three times it: about 40 minutes with three seeds.
hydra:
  sweeper:
    params:
      model: piers,baseline1
      train.max_steps: 1000,3000
      seed: 0,1,2                # three seeds, as the tables (one at the tiny scale)
