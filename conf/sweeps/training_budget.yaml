# @package _global_
# Not in the paper: Piers and Baseline I trained for more iterations on the elastic beam,
# to check the README's reading that Baseline I leads at the default scale because the
# default budget is small. The learning-rate decay spans whatever max_steps is.
defaults:
  - layout: study
  - override /data: elastic_beam
sweep:
  x: null                           # two models: one row per model and budget
  label: model, iterations
