# @package _global_
# As the elastic beam, trained for 350,000 iterations (paper Sec. 4.2).
defaults:
  - /scale/elastic_beam/paper
  - _self_
train:
  max_steps: 350000
scale:
  sizes_of: elastoplastic_beam           # these sizes are this scene's (src/harness/config.py refuses them with another)
