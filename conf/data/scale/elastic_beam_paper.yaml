# @package _global_
# Paper Sec. 4.1: 660 / 33 / 33 trajectories of 2002 steps.
data:
  steps: 2002
  splits:
    train: {trajectories: 660}
    valid: {trajectories: 33}
    test: {trajectories: 33}
    sine: {trajectories: 33}
