# @package _global_
# Several seeds of whatever the command selects; with an experiment, one sweep per table:
#   python -m src.run sweeps=seeds experiment=table2      # Table 2, all models, 3 seeds
# The runs go where the experiment puts its own (a finished run of the same config is
# reused), and the report's tables show mean +- spread over seeds.
sweep:
  study: false
  x: null
  label: model
  values:
    tiny: {seed: "0,1"}
    default: {seed: "0,1,2"}
    paper: {seed: "0,1,2"}
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      seed: ${sweep.values.${scale.name}.seed}
