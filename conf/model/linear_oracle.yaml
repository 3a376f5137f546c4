# The linear oracle (src/models/linear.py): ridge regression solved in closed form on the
# training windows, from Baseline I's standardised inputs with one hop of sum aggregation
# (a node's features, loads and globals, and the sum of its incoming edges' features) to
# the same standardised targets. The floor a learned model must clear: every table's row.
name: linear_oracle
label: Linear oracle
window: 1
batch_size: 512                          # windows per batch of the fit (speed only)
features:                                # Baseline I's (conf/model/baseline1.yaml), per scene
  node: ${setting:features.node}
  force: ${setting:features.force}
  edge: ${setting:features.edge}
  globals: ${setting:features.globals}
loads_through_mass: ${setting:loads_through_mass}   # a(n) = M^-1 F(n) + the learned rest (src/graphs/fixed.py)
hidden_init: zero                        # no hidden state
loss: {acc_weight: 1.0, force_weight: 0.0, stress_weight: 1.0}
noise: {std: 0.0, gamma: 0.1}            # fitted to the recorded states as they are
net:
  _target_: src.models.linear.LinearOracle
  ridge: 1.0e-6                          # x the mean of the normal matrix's diagonal

settings:
  all:
    loads_through_mass: false
  beam:
    loads_through_mass: true             # as Baseline I's: the same floor for the same task
    features:
      node: [displacement, boundary, velocity, prev_velocity, prev_acceleration]
      force: [external_force]
      edge: [prev_chord, chord]
      globals: [gravity, dt]
  plate:
    features:
      node: [displacement, velocity, prev_velocity, prev_acceleration, node_type]
      force: [external_force]
      edge: [mesh_edge, world_edge, edge_displacement, edge_velocity]
      globals: []
  plate@paper:
    features:
      node: [prev_velocity, prev_acceleration, displacement, node_type]
      edge: [mesh_edge, world_edge]
  cloth: &cloth
    features:
      node: [velocity, node_type]
      force: []
      edge: [mesh_edge, world_edge]
      globals: []
  flag_simple: *cloth
  beam@paper: {loads_through_mass: false}
