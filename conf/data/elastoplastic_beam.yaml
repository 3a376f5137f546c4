# The same beam in bilinear elastoplastic material (paper Sec. 4.2, Eq. 14, Fig. 6).
defaults:
  - elastic_beam
  - _self_

name: elastoplastic_beam
report:
  table: table3
  title: One-step and multi-step displacement prediction error for the elastoplastic beam
material:
  model: bilinear
  hardening_modulus: 1.0e9  # Pa, H; slope after yield E H / (E + H) = 0.72e9 Pa
  # The paper's 2e5 Pa makes the beam yield under its own weight: the peak bending stress
  # at midspan under gravity is 1.6e7 Pa, 80 times that. 2.5e7 Pa keeps the gravity state
  # elastic (64 % of yield) so that the stronger loads, not the weight, cause yielding.
  yield_stress: 2.5e7       # Pa, sigma_Y0 (paper: 2e5, reachable by override)
  hardening: kinematic      # bilinear hysteresis of Fig. 6; or isotropic
section:
  depth_points: 9           # resolve the yield front through the depth
  length_points: 5
