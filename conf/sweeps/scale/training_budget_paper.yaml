# @package _global_
# A quarter of the paper's 230,000 iterations and all of them.
hydra:
  sweeper:
    params:
      model: piers,baseline1
      train.max_steps: 57500,230000
      seed: 0,1,2                # three seeds, as the tables (one at the tiny scale)
