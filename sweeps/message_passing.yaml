# @package _global_
# Fig. 12b: Piers' rollout error against its message-passing steps per time step, plate.
#   python -m src.run sweeps=message_passing [scale=default|paper|tiny]
defaults:
  - override /data: plate
  - override /model: piers
sweep:
  study: true
  x: model.net.message_passing
  label: message-passing steps
  values:                           # per scale: the cost per iteration grows with the steps
    tiny: {steps: "1,2", seed: "0"}
    default: {steps: "2,5,10", seed: "0,1,2"}
    paper: {steps: "10,15,20,25,30", seed: "0,1,2"}
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      model.net.message_passing: ${sweep.values.${scale.name}.steps}
      seed: ${sweep.values.${scale.name}.seed}
