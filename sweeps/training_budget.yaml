# @package _global_
# Not in the paper: Piers and Baseline I trained for more iterations on the elastic beam,
# whether more budget changes their order. The learning-rate decay spans whatever
# max_steps is; each model trains its model.budget times it (Piers on the beams at the
# default scale: 1.6 x, the same wall time as Baseline I's).
#   python -m src.run sweeps=training_budget [scale=default|paper|tiny]
defaults:
  - override /data: elastic_beam
sweep:
  study: true
  x: null                           # two models: one row per model and budget
  label: model, iterations
  values:                           # per scale: the default budget and three times it (paper: a
                                    # quarter of it and all of it)
    tiny: {steps: "6,12", seed: "0"}
    default: {steps: "1000,3000", seed: "0,1,2"}
    paper: {steps: "57500,230000", seed: "0,1,2"}
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      model: piers,baseline1
      train.max_steps: ${sweep.values.${scale.name}.steps}
      seed: ${sweep.values.${scale.name}.seed}
