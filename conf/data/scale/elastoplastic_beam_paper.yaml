# @package _global_
# As the elastic beam, trained for 350,000 iterations (paper Sec. 4.2).
defaults:
  - elastic_beam_paper
train:
  max_steps: 350000
