# @package _global_
# Fig. 13-14 (Sec. 5.2): every model trained on white-noise loads and tested on the unseen
# F_am sin(20 pi t) loads at node 2 (the data's `sine` split), elastic beam. The grid's
# undefined cells (Baseline I with a Piers ablation) are skipped with a message.
#   python -m src.run sweeps=sine_generalization [scale=default|paper|tiny]
defaults:
  - override /data: elastic_beam
eval:
  split: sine
sweep:
  study: true
  x: null                           # no numeric axis: one row per model
  label: model
  values:
    tiny: {seed: "0"}
    default: {seed: "0,1,2"}
    paper: {seed: "0,1,2"}
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      model: piers,baseline1,linear_oracle
      ablation: none,zero_hidden,no_force_loss
      seed: ${sweep.values.${scale.name}.seed}
