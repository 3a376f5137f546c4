# A toy model (tests/toy_model/toy.py): the config a new model brings, in conf/model/.
name: toy
label: Toy
window: 1                                # trained one step at a time
batch_size: ${setting:batch_size}
features:                                # what it sees, names from src/graphs/<scene>.py
  node: ${setting:features.node}
  force: ${setting:features.force}
  edge: ${setting:features.edge}
  globals: ${setting:features.globals}
loads_through_mass: false
hidden_init: zero                        # no hidden state
loss: {acc_weight: 1.0, force_weight: 0.0, stress_weight: 1.0}
noise: {std: 0.0, gamma: 0.1}
net:
  _target_: tests.toy_model.toy.LinearMessagePassing

settings:                                # per scene (src/harness/config.py model_setting)
  all:
    batch_size: 8
  beam:
    features: {node: [displacement, velocity, boundary], force: [external_force], edge: [chord], globals: [gravity]}
  plate:
    features: {node: [velocity, node_type], force: [external_force], edge: [world_edge], globals: []}
  cloth:
    features: {node: [velocity, node_type], force: [], edge: [mesh_edge, world_edge], globals: []}
