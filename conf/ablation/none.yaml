# @package _global_
# The model as configured.
ablation:
  name: none
  label: null
  applies_to: null        # every model
  needs_edge_forces: false
