# Piers (paper Sec. 3.2, Table A1): recurrent GNN cell, GRU edge update whose hidden
# state is the element internal forces, teacher-forced over windows.
name: piers
label: Piers
window: ${train.piers.window}            # time steps per training window (paper: 1000)
batch_size: ${train.piers.batch_size}    # windows per batch
features:                                # from src/graphs/<scene>.py
  node: [prev_displacement, displacement, boundary]   # Eq. 5: d(n-1), Vd = (d(n), b)
  force: [external_force]                              # Eq. 5: Ve, used in the node update only
  edge: [prev_chord, chord]                            # Eq. 6: (cos, sin, dl) at n-1 and n
  globals: [gravity, dt]                               # u = (g, dt)
hidden_init: internal_force              # Eq. 7: element forces at the window start; zero = Baseline II
loss:
  acc_weight: 1.0                        # c1, Eq. 12
  force_weight: 0.01                     # c2, Eq. 12; 0 = Baseline III
noise:
  std: 0.0                               # no training noise on beams (paper: plate and cloth only)
  gamma: 0.1
net:
  _target_: src.models.piers.Piers
  hidden_size: 6                         # = the six element end forces
  node_size: 9                           # node update output (Table A1: MLP 128*128*9)
  width: 128
  layers: 2
  message_passing: ${train.piers.message_passing}
