# @package _global_
# Fig. 12a: Piers' rollout error against the length of its training windows, elastic beam.
#   python -m src.run sweeps=window_length [scale=default|paper|tiny]
defaults:
  - override /data: elastic_beam
  - override /model: piers
sweep:
  study: true
  x: model.window                   # the swept value on the plot's x axis
  label: training window (steps)
  values:                           # per scale: windows up to 100 steps fit the default budget
    tiny: {window: "5,10", seed: "0"}
    default: {window: "10,25,50,100", seed: "0,1,2"}
    paper: {window: "100,250,500,1000,1500", seed: "0,1,2"}
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      model.window: ${sweep.values.${scale.name}.window}
      seed: ${sweep.values.${scale.name}.seed}
