# Baseline I (Table A1): the GNS / MeshGraphNets encode-process-decode network,
# trained one step at a time with input noise.
name: baseline1
label: Baseline I
window: 1
batch_size: ${setting:batch_size}
features:                                # per scene (Tables A1-A3); the same edge input as Piers
  node: ${setting:features.node}
  force: ${setting:features.force}
  edge: ${setting:features.edge}
  globals: ${setting:features.globals}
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
hidden_init: zero                        # no hidden state
loss:
  acc_weight: 1.0
  force_weight: 0.0
  stress_weight: 1.0                     # extra node target where the scene records it (plate)
noise:
  std: ${setting:noise_std}              # x the std of one step's displacement change
  gamma: 0.1                             # MeshGraphNets' target correction
  relative: ${setting:noise_relative}    # std in proportion to each window's own motion (its RMS step)
net:
  _target_: src.models.mpnn.EncodeProcessDecode
  latent: ${setting:latent}
  width: ${setting:width}
  layers: 2
  message_passing: ${setting:message_passing}
  layer_norm: ${setting:layer_norm}      # MeshGraphNets' LayerNorm after every MLP but the decoder

# The values above that differ by scene and scale, at the default scale; `<scene>@<scale>`
# changes them at one scale (src/harness/config.py model_setting). The command line wins.
settings:
  all:
    loads_through_mass: false
    free_running: 0
    amplitude_features: []
    amplitude_loss_power: 0
    latent: 128
    width: 128
    noise_std: 0.1
    noise_relative: false                # true on the plate: diverged by step 150 (docs/learning_study.md)
    layer_norm: true
  beam:                                  # docs/learning_study.md
    batch_size: 256                      # 4 x the windows of 10 message-passing steps for the same time
    message_passing: 2                   # 10 in the paper: an element's forces need one hop
    noise_std: 0.03                      # 0.1 shifts the targets by most of an acceleration's std
    layer_norm: false                    # LayerNorm hides the load amplitude (three decades)
    loads_through_mass: true             # 1-step 4.5e-5 -> 3.8e-5 m, 700-step 0.17 -> 0.12 m (seed 0)
    features:                            # Vd, Ve, the two latest velocities and the previous acceleration
      node: [displacement, boundary, velocity, prev_velocity, prev_acceleration]
      force: [external_force]
      edge: [prev_chord, chord]
      globals: [gravity, dt]
  beam@paper: {batch_size: 1, message_passing: 10, noise_std: 0.1, layer_norm: true, loads_through_mass: false}
  beam@tiny: {batch_size: 8, message_passing: 2}
  plate:                                 # docs/learning_study.md
    batch_size: 48                       # 6 x the windows of a network a quarter the size, in the same time:
    latent: 64                           # 600 steps of 8 saw less than half the training windows once
    width: 64
    message_passing: 3                   # 20 in the paper (plate@paper); 3 hops hold most of what is predictable
    features:                            # Table A2's, with the velocity at its own scale and the edges' motion
      node: [displacement, velocity, prev_velocity, prev_acceleration, node_type]
      force: [external_force]
      edge: [mesh_edge, world_edge, edge_displacement, edge_velocity]
      globals: []
    amplitude_features: [velocity, prev_velocity, prev_acceleration, external_force, edge_velocity]   # loads
                                         # over three decades, near-linear response: rollouts stay finite
    amplitude_loss_power: 2              # the loss weighed by physical size, as the test RMSE is (1-step 0.80 -> 0.68 x)
  plate@paper: {batch_size: 1, message_passing: 20, latent: 128, width: 128, amplitude_features: [], amplitude_loss_power: 0,
                features: {node: [prev_velocity, prev_acceleration, displacement, node_type], edge: [mesh_edge, world_edge]}}
  plate@tiny: {message_passing: 2, batch_size: 8}
  cloth: &cloth
    batch_size: 8
    message_passing: 5                   # 15 in Table A3 (cloth@paper): a 2-core budget
    features:
      node: [velocity, node_type]
      force: []
      edge: [mesh_edge, world_edge]
      globals: []
  cloth@paper: {batch_size: 1, message_passing: 15}
  cloth@tiny: {message_passing: 2}
  flag_simple: {<<: *cloth, message_passing: 15}
  flag_simple@paper: {batch_size: 1}
  flag_simple@tiny: {message_passing: 2}
