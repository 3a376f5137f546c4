# @package _global_
# Same sizes as the elastic beam (paper Sec. 4.2).
defaults:
  - /scale/elastic_beam/default
  - _self_
scale:
  sizes_of: elastoplastic_beam           # these sizes are this scene's (src/harness/config.py refuses them with another)
