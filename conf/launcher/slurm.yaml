# @package _global_
# One SLURM job per run of a multirun (hydra-submitit-launcher); each job trains on its
# node's GPUs with trainer=ddp when gpus_per_node > 1. Values for your cluster:
#   python -m src.run sweeps=seeds experiment=table2 scale=paper launcher=slurm \
#     hydra.launcher.partition=gpu hydra.launcher.gpus_per_node=1 hydra.launcher.timeout_min=1440
defaults:
  - override /hydra/launcher: submitit_slurm
hydra:
  launcher:
    partition: null            # your cluster's partition
    gpus_per_node: 1
    tasks_per_node: ${hydra.launcher.gpus_per_node}   # one process per GPU, as Lightning's DDP expects
    cpus_per_task: 8
    mem_gb: 64
    nodes: 1
    timeout_min: 1440          # 24 h: a paper-scale run on one GPU
    submitit_folder: ${hydra.sweep.dir}/.submitit/%j
