# Baseline I (Table A1): the GNS / MeshGraphNets encode-process-decode network,
# trained one step at a time with input noise.
name: baseline1
label: Baseline I
window: 1
batch_size: ${train.baseline1.batch_size}
features: ${data.inputs.baseline1}      # per scene (Tables A1-A3); the same edge input as Piers
hidden_init: zero                        # no hidden state
loss:
  acc_weight: 1.0
  force_weight: 0.0
  stress_weight: 1.0                     # extra node target where the scene records it (plate)
noise:
  std: ${train.baseline1.noise_std}      # x the std of one step's displacement change
  gamma: 0.1                             # MeshGraphNets' target correction
net:
  _target_: src.models.mpnn.EncodeProcessDecode
  latent: 128
  width: 128
  layers: 2
  message_passing: ${train.baseline1.message_passing}
