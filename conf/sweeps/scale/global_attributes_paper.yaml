# @package _global_
hydra:
  sweeper:
    params:
      data.inputs.piers.globals: "[gravity,dt],[]"
      seed: 0,1,2                # three seeds, as the tables (one at the tiny scale)
