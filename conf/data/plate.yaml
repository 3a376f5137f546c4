# Thin elastic plate clamped along one short edge (paper Sec. 4.3, Table 4); ground truth by
# the geometrically nonlinear shell in src/physics/shell.py (CST membrane with Green-Lagrange
# strain + rotation-free BST-type bending triangle), integrated by the explicit central-
# difference scheme of src/physics/explicit.py. Sizes per scale are in scale/plate/*.yaml.
name: plate
scene: plate
edge_forces: false          # internal forces live in triangles, not along edges: no Piers force loss
report:
  table: table5             # the paper's table for this scene
  title: One-step and multi-step displacement prediction error for the elastic plate
  unit: 1.0e-3              # errors are shown in multiples of this (as in the paper)
  targets:
    stress: {unit: 1.0e6, si: Pa}   # von Mises stress errors in MPa
resolution: [mesh.length_divisions, mesh.width_divisions]   # the keys that set the mesh size (src.cost)
geometry:                   # Table 4
  length: 0.1               # m, along x; the clamped short edge is at x = 0
  width: 0.05               # m, along y
  thickness: 0.002          # m
mesh:                       # a grid of rectangles, each cut into two triangles along the same diagonal
  length_divisions: 20      # 20 x 10 x 2 = 400 triangles (the paper's count), 231 nodes
  width_divisions: 10
supports:
  clamped_edge: x_min       # the short edge at x = 0 (or x_max, y_min, y_max; none is refused)
material:                   # Table 4
  youngs_modulus: 2.1e9     # Pa
  poissons_ratio: 0.3
  density: 7850.0           # kg/m^3
damping:
  # Table 4's ratio of 1 (reachable: ratio: 1.0) damps the first mode critically, so a
  # trajectory would barely vibrate; 5 % (as the beams) leaves a ringing response.
  ratio: 0.05
  # mass: C = alpha M with the ratio at the first listed mode; higher modes get ratio x
  # f1 / fn (first torsion 1.2 %, second bending 0.8 %). rayleigh (alpha M + beta K with the
  # ratio at both listed modes) also works, but its beta K term damps the in-plane modes (up
  # to 50 kHz) hundreds of times over critical, and the explicit step shrinks with it:
  # 5 % Rayleigh at modes 1 and 3 takes 7928 substeps per data step instead of 98 (81 x the time).
  kind: mass
  modes: [1, 3]             # of the linearised plate: 1st bending, 1st torsion, 2nd bending
gravity: 9.806              # m/s^2, along -z; sags the tip by 1.3 mm at rest
dt: 5.0e-4                  # s between recorded states: 117 per period of mode 1 (17.1 Hz), 28
                            # of the first torsion (72.6 Hz), 19 of the second bending (106 Hz)
steps: ???                  # recorded states per trajectory, from the scale
solver:
  # Explicit central differences (src/physics/explicit.py): the highest in-plane mode (50 kHz
  # on the default mesh) limits the step to 6.4 us, so 98 substeps per data step, ~75 us per
  # trajectory and substep on one CPU core in batches of 32 (3 s per 400-step trajectory).
  # An implicit scheme could step at ~dt / 4 but would need a Newton solve with a new tangent
  # (18 x 18 per bending patch) and a sparse factorisation per step and trajectory: more work
  # per trajectory than the ~40k cheap, batched explicit substeps, and no batching.
  substep: auto             # or a step in seconds; refused above the stable limit
  courant: 0.8              # auto step = courant * stable limit, rounded down to divide dt
  batch: 32                 # trajectories integrated at once (speed only, not hashed)
  keep_freed_memory: true   # glibc keeps freed heap for the force kernels' temporaries: 2-4 x faster;
                            # process-wide (src/physics/memory.py), so an explicit opt-in (not hashed)
  fd_step: 1.0e-8           # m, finite-difference step of the linearised stiffness
  equilibrium:              # dynamic relaxation to the static state under gravity
    ramp_periods: 1.0       # gravity ramped in over this many first-mode periods
    tolerance: 1.0e-6       # out-of-balance force relative to the largest nodal weight (moves
                            # the tip < 1e-9 m; round-off sets a floor near 3e-12)
    max_periods: 50.0
loads:
  white_noise:              # Gaussian nodal forces on every free node, fresh at every data step
    dofs: [x, y, z]
    force_std: [0.003, 3.0] # N per node and direction, log-uniform between trajectories
    stratified: true        # a split's k-th of n trajectories draws from the k-th of n equal log-bins,
                            # so the 4 validation trajectories span the test's loads too (false: all at random)
splits:                     # trajectory counts per scale; each split has its own seed
  train: {trajectories: "???", seed: 0, load: white_noise}
  valid: {trajectories: "???", seed: 1, load: white_noise}
  test: {trajectories: "???", seed: 2, load: white_noise}
