# @package _global_
# Fig. 12b: Piers' rollout error against its message-passing steps per time step, plate.
defaults:
  - layout: study
  - override /data: plate
  - override /model: piers
sweep:
  x: train.piers.message_passing
  label: message-passing steps
