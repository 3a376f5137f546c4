# Piers (paper Sec. 3.2, Table A1): recurrent GNN cell, GRU edge update whose hidden
# state is the element internal forces, teacher-forced over windows.
name: piers
label: Piers
window: ${setting:window}                # time steps per training window (paper: 1000 on the beams)
batch_size: ${setting:batch_size}        # windows per batch
budget: ${setting:budget}                # training steps as a multiple of the scale's train.max_steps
features:                                # what the network sees (Tables A1-A3), names from src/graphs/<scene>.py
  node: ${setting:features.node}
  force: ${setting:features.force}       # loads, used in the node update only (Eq. 5: Ve)
  edge: ${setting:features.edge}
  globals: ${setting:features.globals}
  frame: ${setting:features.frame}       # {edge feature: its channels, null = all}: they multiply the hidden
                                         # states summed at the nodes (src/models/gru.py receiver_sums); not
                                         # in the paper
loads_through_mass: ${setting:loads_through_mass}   # a(n) = M^-1 F(n) + the learned rest (src/graphs/fixed.py)
amplitude:                               # reversible instance normalisation (src/models/module.py step_inputs):
  features: ${setting:amplitude_features}   # these inputs divided by each graph's own amplitude, the
                                         # accelerations multiplied by it; [] = off
  floor: 1.0e-3                          # the smallest amplitude, in training standard deviations
  loss_power: ${setting:amplitude_loss_power}   # each window's loss weighed by amplitude^p: 0 = all alike,
                                         # 2 = by its physical size, as without the scaling
free_running:                            # the window's last steps fed with the model's own predictions,
  steps: ${setting:free_running}         # the gradient through them (src/models/module.py _free_running);
  weight: 1.0                            # 0 = teacher forcing throughout (paper Sec. 3.3); weight: its
                                         # loss's, beside the teacher-forced acceleration loss's c1
hidden_init: physical                    # Eq. 7 (beams: element forces at the window start; meshes:
                                         # mesh-space edges, Tables A2-A3); zero = Baseline II
loss:
  acc_weight: 1.0                        # c1, Eq. 12
  force_weight: 0.01                     # c2, Eq. 12; 0 = Baseline III
  stress_weight: 1.0                     # extra node target where the scene records it (plate)
noise:
  std: ${setting:noise_std}              # x the std of one step's displacement change; the paper adds
  gamma: 0.1                             # noise on plate and cloth only
  relative: ${setting:noise_relative}    # std in proportion to each window's own motion (its RMS step)
net:
  _target_: src.models.piers.Piers
  hidden_size: ${setting:hidden_size}    # the first channels are the physical state (the six
                                         # element end forces on a beam), the rest start at zero
  node_size: ${setting:node_size}        # node update output (Table A1: MLP 128*128*9)
  width: 128
  layers: 2
  message_passing: ${setting:message_passing}   # per time step
  fused_gru: true                        # GRU step as one C loop on the CPU (src/models/fused_gru.c);
                                         # false: torch operations (also where no C compiler is found)

# The values above that differ by scene (data.scene, or data.name) and scale, at the
# default scale; `<scene>@<scale>` changes them at one scale (src/harness/config.py model_setting).
# The command line wins over all of them: model.window=100.
settings:
  all:
    loads_through_mass: false
    free_running: 0
    amplitude_features: []
    amplitude_loss_power: 0
    noise_relative: false
    hidden_size: 6                       # the paper's: the six element end forces
    node_size: 9
    features: {frame: {}}
    budget: 1.0
  beam:                                  # docs/learning_study.md
    hidden_size: 32                      # 6 bounded GRU channels are too narrow (1-step 0.33 -> 0.22 x)
    window: 50                           # 1000 in the paper (beam@paper): a 2-core budget
    batch_size: 12                       # 32 with one hop costs the same: depth buys more (docs/learning_study.md)
    message_passing: 2                   # one hop reaches every input an element's forces need, but not the depth
    noise_std: 0.03                      # none in the paper: at our budget the only cure for diverging rollouts
    loads_through_mass: true             # the network learns what M^-1 F(n) does not explain
    features:                            # Eq. 5-6 and u = (g, dt), Eq. 4, with Baseline I's node inputs:
      node: [displacement, boundary, velocity, prev_velocity, prev_acceleration]   # the velocity at its own scale
      force: [external_force]
      edge: [prev_chord, chord]          # (cos, sin, dl) at n-1 and n
      globals: [gravity, dt]
      frame: {chord: [0, 1]}             # its (cos, sin): each element's forces turned into the world's
                                         # frame before the sum (docs/learning_study.md)
  beam@paper: {window: 1000, batch_size: 1, hidden_size: 6, noise_std: 0.0, loads_through_mass: false,
               features: {node: [prev_displacement, displacement, boundary], frame: {}}}
  elastic_beam@default:                  # as many steps per batch, a shorter time loop, and in the time saved
    window: 20                           # 1.6 x the steps: the wall time of the 1000 steps of 50-step windows,
    batch_size: 30                       # and of Baseline I's 1000. Not on the elastoplastic beam, whose 100-step
    budget: 1.6                          # error it raised in both seeds tried (docs/learning_study.md)
  beam@tiny: {window: 10, batch_size: 4}
  plate:                                 # Table A2: 20-step windows; the rest docs/learning_study.md (plate)
    window: 20
    batch_size: 4
    hidden_size: 32                      # 6 GRU and 9 node channels were the plate's bottleneck (1-step 0.99 -> 0.64 x)
    node_size: 32
    message_passing: 3                   # 20 in the paper (plate@paper); 3 hops hold most of what is predictable
    noise_std: 0.3                       # 0.1: rollouts diverge at the largest loads (step 114-172); 1.0: 1-step 0.78 x
    noise_relative: true                 # with 350-step validation rollouts: finite in 3 of 3 seeds, 1 of 2 without
    features:                            # Baseline I's: Table A2's, the velocity at its own scale, the edges' motion
      node: [displacement, velocity, prev_velocity, prev_acceleration, node_type]
      force: [external_force]
      edge: [mesh_edge, world_edge, edge_displacement, edge_velocity]
      globals: []
    amplitude_features: [velocity, prev_velocity, prev_acceleration, external_force, edge_velocity]   # as Baseline I's
    amplitude_loss_power: 2
  plate@paper: {batch_size: 1, message_passing: 20, hidden_size: 6, node_size: 9, noise_std: 0.1, noise_relative: false,
                amplitude_features: [], amplitude_loss_power: 0,
                features: {node: [prev_velocity, prev_acceleration, displacement, node_type],
                           edge: [mesh_edge, world_edge]}}   # Table A2
  plate@tiny: {window: 5, message_passing: 2}
  cloth: &cloth                          # Table A3: 20-step windows, 5 steps
    window: 20
    batch_size: 4
    message_passing: 5
    noise_std: 0.1
    features:                            # velocity and node type; the wind is no input (as in MeshGraphNets)
      node: [velocity, node_type]
      force: []
      edge: [mesh_edge, world_edge]
      globals: []
  cloth@paper: {batch_size: 1}
  cloth@tiny: {window: 5, message_passing: 1}
  flag_simple: *cloth
  flag_simple@paper: {batch_size: 1}
  flag_simple@tiny: {window: 10, message_passing: 1}
