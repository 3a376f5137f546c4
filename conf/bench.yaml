# What results/bench/README.md holds the benchmarks' figures against (issue targets).
targets:
  train_fraction_of_peak:        # Piers' training FLOP rate / fp32 matmul rate, per scene
    elastic_beam: [0.5]          # performance issue
    plate: [0.3, 0.5]            # mesh-scene issue; performance issue
    cloth: [0.3]                 # mesh-scene issue
  rollout_speedup:               # fastest model's trajectory-steps/s / the solver's, per scene
    plate: 10.0                  # performance issue
    cloth: 10.0
  scaling_exponent: 1.0          # learned-model cost per step ~ nodes^exponent, at most this
  quality:                       # time to quality: validation 1-step RMSE at most these x zero acceleration's
    elastic_beam: [0.5, 0.2]     # learning issue
    plate: [0.5]
  peer_ratio:                    # the fastest peer's time / ours, at least (peers issue)
    any: 1.0                     # never slower than a peer, in training and rollout
    piers: 1.5                   # Piers, where the fused kernel and the grouping apply
  generate_seconds:              # data generation, per scene and scale
    elastic_beam/paper: 120
    plate/default: 300
    cloth/default: 300
