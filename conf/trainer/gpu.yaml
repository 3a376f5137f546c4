# One CUDA GPU (trainer=gpu). The module moves its graph with it, and rollouts run on
# its device. Some CUDA kernels (scatter-adds, sparse products) have no deterministic
# version: Lightning warns about them instead of stopping, so runs repeat only to
# floating-point tolerance on a GPU.
defaults:
  - default
accelerator: gpu
devices: 1
deterministic: warn
