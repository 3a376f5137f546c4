# @package _global_
# Fig. 12c: Piers with and without the global attributes g and dt, elastic beam.
defaults:
  - layout: study
  - override /data: elastic_beam
  - override /model: piers
sweep:
  x: data.inputs.piers.globals
  label: global attributes
