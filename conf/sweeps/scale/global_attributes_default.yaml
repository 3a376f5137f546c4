# @package _global_
hydra:
  sweeper:
    params:
      data.inputs.piers.globals: "[gravity,dt],[]"
