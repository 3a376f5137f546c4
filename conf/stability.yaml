# `python -m src.stability data=<scene> [scale=default]`: every trained model of the scene's
# table (results/runs/<scene>/<scale>/), rolled out on stress cases it never saw
# (stress_cases below) for twice the longest report horizon; the reference solver's
# own stability on the same cases beside it. Writes results/<scene>/stability[_<scale>].*.
defaults:
  - paths
  - data: elastic_beam
  - scale: default
  - scale/${data}/${scale}
  - _self_
  - override hydra/job_logging: stdout
  - override hydra/hydra_logging: none

horizon_factor: 2        # rollouts run this many times the longest table horizon
split: test              # the split whose seeds and trajectory count the stress cases reuse

hydra:
  run:
    dir: .
  output_subdir: null    # not a run: no run folder

# Per scene; each case scales (x factor) or sets keys of the scene's data config for its test split.
stress_cases:
  # The beams: loads are the white-noise std (training amplitudes 1e4-1e7 N); the stiffer
  # elastoplastic beam keeps its yield stress.
  elastic_beam: &beam
    loads_3x:
      scale: {loads.white_noise.force_std: 3.0, loads.white_noise.moment_std: 3.0}
    loads_10x:
      scale: {loads.white_noise.force_std: 10.0, loads.white_noise.moment_std: 10.0}
    stiffer_material:       # 10 x E: the solver takes more substeps, the models see faster waves
      scale: {material.youngs_modulus: 10.0}
    undamped:
      set: {damping.ratio: 0.0}
  elastoplastic_beam: *beam
  plate:                    # nodal white-noise forces (training: 0.003-3 N std)
    loads_3x:
      scale: {loads.white_noise.force_std: 3.0}
    loads_10x:
      scale: {loads.white_noise.force_std: 10.0}
    stiffer_material:
      scale: {material.youngs_modulus: 10.0}
    undamped:
      set: {damping.ratio: 0.0}
  cloth:                    # the wind's drag grows with the square of the speed: x sqrt(3), x sqrt(10)
    loads_3x:
      scale: {wind.speed: 1.7320508}
    loads_10x:
      scale: {wind.speed: 3.1622777}
    stiffer_material:
      scale: {material.stretch_stiffness: 10.0, material.bending_stiffness: 10.0}
    undamped:
      set: {damping.mass: 0.0, damping.stiffness: 0.0}
