# The paper's Tables 2, 3, 5 and 6 (../shared/paper/piers-paper.md): displacement RMSE at
# 1 step and at each rollout horizon, in each table's unit (x 1e-4 m for the beams, x 1e-3
# m for the plate and the cloth), at the paper's scale (its data, its 230k-800k iterations
# on a GPU). The report sets ours beside them (src/reports/paper.py); these are the
# paper's figures, not ours.
table2:                 # elastic beam
  unit: 1.0e-4
  horizons: [100, 200, 300, 400, 500, 600, 700]
  rows:
    Piers: [0.36, 12.59, 24.60, 45.31, 68.30, 123.31, 237.19, 693.62]
    Baseline I: [1.32, 144.60, 1166.86, 5862.48, 15561.67, 28560.99, 43100.23, 58612.25]
    Baseline II: [0.26, 32.93, 115.22, 625.47, 3652.60, 12691.45, 31302.65, 62381.63]
    Baseline III: [0.47, 15.58, 48.88, 100.90, 168.82, 244.85, 444.78, 1421.58]
  differences: >-
    the paper: 660 training trajectories, 230,000 iterations, 1000-step windows and Piers' six
    hidden channels; ours: 64 trajectories, 1000 iterations, 50-step windows, 32 hidden
    channels and Baseline I with 2 message-passing steps, no LayerNorm (docs/learning_study.md).
table3:                 # elastoplastic beam
  unit: 1.0e-4
  horizons: [100, 200, 300, 400, 500, 600, 700]
  rows:
    Piers: [0.79, 18.84, 50.93, 159.41, 453.36, 864.51, 1429.44, 2795.62]
    Baseline I: [0.87, 48.62, 264.0, 994.81, 2890.87, 6126.75, 10154.33, 15121.15]
    Baseline II: [1.01, 67.52, 712.31, 2618.42, 6460.01, 12226.27, 19558.76, 27847.66]
    Baseline III: [0.92, 25.13, 79.85, 261.99, 1186.75, 3307.29, 6931.07, 12208.17]
  differences: >-
    the paper: 660 training trajectories, 350,000 iterations, 1000-step windows and Piers' six
    hidden channels; ours: 64 trajectories, 1000 iterations, 50-step windows, 32 hidden
    channels and Baseline I with 2 message-passing steps, no LayerNorm (docs/learning_study.md).
table5:                 # plate
  unit: 1.0e-3
  horizons: [50, 100, 150, 200, 250, 300, 350]
  rows:
    Piers: [5.20, 16.98, 30.22, 63.13, 352.7, 2814.62, 11625.40, 31799.12]
    Baseline I: [2.60, 46.08, 910.12, 4126.14, 12702.18, 29054.85, 54674.76, 90579.85]
    Baseline II: [5.25, 60.69, 248.54, 497.24, 2496.35, 8057.84, 18338.23, 33973.60]
  differences: >-
    the paper: 800,000 iterations with 20 message-passing steps and Piers' six hidden channels;
    ours: 32 trajectories of 400 steps with loads over three decades, 600 iterations on windows
    at every step, 3 message-passing steps, 32 hidden channels and inputs scaled by each
    graph's amplitude, on our own plate (src/physics/shell.py, docs/learning_study.md).
table6:                 # cloth (the paper's FLAGSIMPLE; ours is our generated flag)
  unit: 1.0e-3
  horizons: [50, 100, 150, 200, 250, 300, 350, 400]
  rows:
    Piers: [28.81, 259.75, 257.08, 229.46, 213.90, 202.37, 194.09, 188.57, 184.55]
    Baseline I: [32.46, 239.02, 254.79, 231.93, 221.88, 212.33, 205.82, 201.50, 198.56]
    Baseline II: [18.00, 733.06, 868.39, 888.90, 850.62, 828.90, 822.11, 824.41, 830.58]
  differences: >-
    the paper: DeepMind's FLAGSIMPLE (3028 triangles), 340,000 iterations; ours: our own generated
    flag (256 triangles), 32 trajectories, 600 iterations, 5 message-passing steps.
