# A flag pinned along its pole, streaming and flapping in gusty wind under gravity: the
# project's own counterpart of MeshGraphNets' FLAGSIMPLE (paper Sec. 4.4, Table 6), with
# the same fields (mesh_pos, cells, node_type, world positions) so one pipeline serves both.
# Ground truth by src/physics/cloth.py. Mesh and data sizes per scale: scale/cloth/*.yaml.
name: cloth
scene: cloth
edge_forces: false          # forces act in triangles, not along edges: no Piers force loss
report:
  table: table6             # the paper's table for this scene
  title: One-step and multi-step displacement prediction error for the cloth
  unit: 1.0e-3              # errors are shown in multiples of this (as in the paper)
resolution: [geometry.cells]   # the key that sets the mesh size (python -m src.cost coarsens it)
geometry:                   # the flag lies in the x-z plane; the pole is its edge at x = 0
  width: 2.0                # m, along mesh u = world x, away from the pole
  height: 1.0               # m, along mesh v = world z, along the pole
  cells: ???                # [along width, along height] grid cells, two triangles each; from the scale
material:                   # a light flag fabric
  areal_density: 0.2        # kg/m^2
  stretch_stiffness: 5000.0 # N/m, Young's modulus x thickness; sets the stable substep (~sqrt of it)
  poisson: 0.3              # in [0, 0.5)
  bending_stiffness: 5.0e-4 # N m, B of W = B/2 kappa^2 per area; bending length (B / (rho g))^(1/3) = 6 cm
damping:                    # Rayleigh C = alpha M + beta K (the wind's drag is the main damping)
  mass: 0.1                 # alpha, 1/s: 0.8 % of critical at the 1 Hz swing of the flag
  stiffness: 2.0e-5         # beta, s: damps the membrane's ringing (3 % of critical at its top mode on the
                            # default mesh, 11 % on the paper mesh), < 0.1 % below 10 Hz
gravity: [0.0, 0.0, -9.81]  # m/s^2, world vector (along the pole, in the flag's plane)
air:
  density: 1.2              # kg/m^3
  normal_drag: 1.0          # C_n of 0.5 rho C_n A (v.n)|v.n| n, v = wind - cloth velocity
  tangential_drag: 0.02     # C_t of 0.5 rho C_t A |v_t| v_t, skin friction along the cloth
wind:                       # free stream: per-trajectory mean plus Ornstein-Uhlenbeck gusts
  speed: [3.0, 10.0]        # m/s, mean speed uniform between trajectories
  spread: 30.0              # deg, mean direction's azimuth uniform in +-spread about +x (horizontal)
  gust_intensity: 0.25      # std of each gust component / mean speed
  gust_time: 1.0            # s, correlation time of the gusts
  ramp: 0.3                 # s, the wind rises from calm with a half-cosine over this time
dt: 0.02                    # s between recorded states (FLAGSIMPLE's)
steps: ???                  # recorded states per trajectory, from the scale
solver:                     # explicit central differences with substeps
  substep: auto             # or a step in seconds; refused above the stable limit of the scheme
  courant: 0.8              # auto step = courant x the limit at rest, rounded down to divide dt; the
                            # margin covers the stiffening under tension up to ~50 % strain (10 x the
                            # default wind stretches edges by 40 %; at courant 0.97 that diverges)
  batch: 32                 # trajectories integrated at once (speed only, not hashed)
  keep_freed_memory: true   # glibc keeps freed heap for the force kernels' temporaries: 2-4 x faster;
                            # process-wide (src/physics/memory.py), so an explicit opt-in (not hashed)
  fd_step: 1.0e-7           # m, finite-difference step of the stiffness for the highest frequency
splits:                     # trajectory counts per scale; each split has its own seed
  train: {trajectories: "???", seed: 0}
  valid: {trajectories: "???", seed: 1}
  test: {trajectories: "???", seed: 2}
