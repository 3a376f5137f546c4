# @package _global_
# The jobs of a multirun in parallel processes on this machine (hydra-joblib-launcher).
# Each job's torch threads: set threads= so that n_jobs x threads <= the cores.
defaults:
  - override /hydra/launcher: joblib
hydra:
  launcher:
    n_jobs: 2
    backend: loky
threads: 1
