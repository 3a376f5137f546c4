# Stress cases for the beams: each scales (x factor) or sets data config keys of the test
# split. The loads are the white-noise std; the training amplitudes span 1e4-1e7 N.
loads_3x:
  scale: {loads.white_noise.force_std: 3.0, loads.white_noise.moment_std: 3.0}
loads_10x:
  scale: {loads.white_noise.force_std: 10.0, loads.white_noise.moment_std: 10.0}
stiffer_material:         # 10 x E: the solver takes more substeps, the models see faster waves
  scale: {material.youngs_modulus: 10.0}
undamped:
  set: {damping.ratio: 0.0}
