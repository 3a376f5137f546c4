# @package _global_
data:
  steps: 120
  splits:
    train: {trajectories: 4}
    valid: {trajectories: 2}
    test: {trajectories: 2}
    sine: {trajectories: 2}
