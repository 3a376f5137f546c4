# @package _global_
# Fig. 12a: Piers' rollout error against the length of its training windows, elastic beam.
# The lengths per scale are in sweeps/scale/window_length_<scale>.yaml.
defaults:
  - layout: study
  - override /data: elastic_beam
  - override /model: piers
sweep:
  x: train.piers.window             # the swept value on the plot's x axis
  label: training window (steps)
