# Simply supported elastic beam (paper Sec. 4.1, Table 1); ground truth by the VFIFE
# solver in src/physics/beam.py. Sizes per scale are in scale/elastic_beam/*.yaml.
name: elastic_beam
scene: beam
edge_forces: true           # element internal forces are recorded: the Piers force loss is defined
report:
  table: table2             # the paper's table for this scene
  title: One-step and multi-step displacement prediction error for the elastic beam
  unit: 1.0e-4              # errors are shown in multiples of this (as in the paper)
resolution: [geometry.elements]   # the keys that set the mesh size (python -m src.cost coarsens them)
geometry:
  length: 70.0              # m
  elements: 10              # 11 nodes, 20 directed edges
  area: 0.06                # m^2
  inertia: 0.625            # m^4; I/A = 10.4 m^2, a deep section: rotary inertia matters (Rayleigh beam)
supports:                   # the paper's b_x1 = b_y1 = b_y11 = 1: a pin at node 0, a roller at node 10
  - {node: 0, fix: [x, y]}
  - {node: -1, fix: [y]}
material:
  model: elastic
  youngs_modulus: 2.6e9     # Pa
  density: 5000.0           # kg/m^3
section:                    # fibre integration, Gauss-Lobatto points (3 x 3 is exact for an elastic beam)
  depth_points: 3
  length_points: 3
damping:                    # Table 1's 5 % damping ratio
  ratio: 0.05
  # rayleigh: C = alpha M + beta K with the ratio at both modes below; mass: C = alpha M with
  # the ratio at the first listed mode only, which leaves the high modes almost undamped
  # (0.06 % at 58 Hz), so white-noise forcing rings in them throughout a trajectory.
  kind: rayleigh
  modes: [1, 4]             # of the linearised beam: 1st and 3rd bending (mode 2 is axial)
gravity: 9.806              # m/s^2, along -y
dt: 0.001                   # s between recorded states (the paper's step)
steps: ???                  # recorded states per trajectory, from the scale
solver:
  substep: auto             # or a step in seconds; refused above the stable limit 2 / omega_max
  courant: 0.8              # auto step = courant * 2 / omega_max, rounded down to divide dt
  batch: 256                # trajectories integrated at once (speed only, not hashed)
  fd_step: 1.0e-6           # m or rad, finite-difference step of the linearised stiffness
  equilibrium:              # dynamic relaxation to the static state under gravity
    ramp_periods: 3.0       # gravity ramped in over this many first-mode periods
    tolerance: 1.0e-7       # out-of-balance force relative to the largest nodal weight (round-off
                            # sets a floor near 1e-11 x E / 2.6e9; 1e-7 moves a node < 1e-6 m in 2 s)
    max_periods: 100.0
loads:
  white_noise:              # Gaussian white noise on one node in one direction per trajectory
    dofs: [x, y, rotation]  # drawn uniformly over the free (node, dof) pairs
    force_std: [1.0e4, 1.0e7]    # N, log-uniform between trajectories: peaks from mm to ~10 m
    moment_std: [1.0e5, 1.0e8]   # N m
  sine:                     # unseen-load test set (Sec. 5.2): F_am sin(20 pi t)
    node: 1                 # the paper's node 2
    dof: y
    frequency: 10.0         # Hz
    amplitude: [1.0e5, 1.0e6]    # N, F_am log-uniform between trajectories
splits:                     # trajectory counts per scale; each split has its own seed
  train: {trajectories: "???", seed: 0, load: white_noise}
  valid: {trajectories: "???", seed: 1, load: white_noise}
  test: {trajectories: "???", seed: 2, load: white_noise}
  sine: {trajectories: "???", seed: 3, load: sine}
