# @package _global_
# Baseline II: Piers whose hidden states start at zero instead of the physical ones.
ablation:
  name: zero_hidden
  label: Baseline II
  applies_to: [piers]
  needs_edge_forces: false
model:
  hidden_init: zero
