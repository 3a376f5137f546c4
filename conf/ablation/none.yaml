# @package _global_
# The model as configured.
ablation:
  name: none
  label: null
  applies_to: [piers, baseline1]
  needs_edge_forces: false
