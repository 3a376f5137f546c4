# @package _global_
# Fig. 12c: Piers with and without the global attributes g and dt, elastic beam.
#   python -m src.run sweeps=global_attributes [scale=default|paper|tiny]
defaults:
  - override /data: elastic_beam
  - override /model: piers
sweep:
  study: true
  x: model.features.globals
  label: global attributes
  values:
    tiny: {seed: "0"}
    default: {seed: "0,1,2"}
    paper: {seed: "0,1,2"}
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      model.features.globals: "[gravity,dt],[]"
      seed: ${sweep.values.${scale.name}.seed}
