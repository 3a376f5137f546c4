# @package _global_
# Same sizes as the elastic beam (paper Sec. 4.2).
defaults:
  - elastic_beam_default
