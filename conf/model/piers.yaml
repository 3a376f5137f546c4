# Piers (paper Sec. 3.2, Table A1): recurrent GNN cell, GRU edge update whose hidden
# state is the element internal forces, teacher-forced over windows.
name: piers
label: Piers
window: ${train.piers.window}            # time steps per training window (paper: 1000)
batch_size: ${train.piers.batch_size}    # windows per batch
features: ${data.inputs.piers}          # per scene (Tables A1-A3), names from src/graphs/<scene>.py
hidden_init: physical                    # Eq. 7 (beams: element forces at the window start; meshes:
                                         # mesh-space edges, Tables A2-A3); zero = Baseline II
loss:
  acc_weight: 1.0                        # c1, Eq. 12
  force_weight: 0.01                     # c2, Eq. 12; 0 = Baseline III
  stress_weight: 1.0                     # extra node target where the scene records it (plate)
noise:
  std: ${train.piers.noise_std}          # x the std of one step's displacement change; the paper adds
  gamma: 0.1                             # noise on plate and cloth only
net:
  _target_: src.models.piers.Piers
  hidden_size: 6                         # = the six element end forces
  node_size: 9                           # node update output (Table A1: MLP 128*128*9)
  width: 128
  layers: 2
  message_passing: ${train.piers.message_passing}
  fused_gru: true                        # GRU step as one C loop on the CPU (src/models/fused_gru.c);
                                         # false: torch operations (also where no C compiler is found)
