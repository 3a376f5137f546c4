# Stress cases for the plate: its nodal white-noise forces (training: 0.003-3 N std) scaled,
# a 10 x stiffer material, no damping.
loads_3x:
  scale: {loads.white_noise.force_std: 3.0}
loads_10x:
  scale: {loads.white_noise.force_std: 10.0}
stiffer_material:
  scale: {material.youngs_modulus: 10.0}
undamped:
  set: {damping.ratio: 0.0}
