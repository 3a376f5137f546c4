# @package _global_
data:
  steps: 2002               # as in the paper: 1000-step windows and 700-step rollouts fit
  splits:
    train: {trajectories: 64}
    valid: {trajectories: 8}
    test: {trajectories: 8}
    sine: {trajectories: 8}
