# @package _global_
# Baseline III: Piers without the physics-informed internal-force term of the loss.
ablation:
  name: no_force_loss
  label: Baseline III
  applies_to: [piers]
  needs_edge_forces: true
model:
  loss:
    force_weight: 0.0
