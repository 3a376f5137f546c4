# @package _global_
# Fig. 13-14 (Sec. 5.2): every model trained on white-noise loads and tested on the unseen
# F_am sin(20 pi t) loads at node 2 (the data's `sine` split), elastic beam.
defaults:
  - layout: study
  - override /data: elastic_beam
eval:
  split: sine
sweep:
  x: null                           # no numeric axis: one row per model
  label: model
