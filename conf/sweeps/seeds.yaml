# @package _global_
# Several seeds of whatever the command selects; with an experiment, one sweep per table:
#   python -m src.run sweeps=seeds experiment=table2      # Table 2, all models, 3 seeds
# The runs go where the experiment puts its own (a finished seed-0 run is reused), and the
# report's tables show mean +- spread over seeds. Seeds per scale: sweeps/scale/seeds_<scale>.yaml.
hydra:
  mode: MULTIRUN
sweep:
  x: null
  label: model
