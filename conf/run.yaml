# `python -m src.run`: train one model on one scene, evaluate it, write metrics.json.
defaults:
  - paths: default
  - data: elastic_beam
  - scale: default
  - data/scale: ${data}_${scale}    # sizes, training budget and report horizons of this scene
  - model: piers
  - ablation: none
  - trainer: default
  - callbacks: default
  - logger: tensorboard
  - _self_
  - experiment: null
  - override hydra/job_logging: stdout

seed: 0
threads: null            # torch intra-op threads; null keeps torch's default (all cores)
ckpt_path: null          # resume training from this checkpoint (must match data and model)
optimized_horizon: 100   # the rollout RMSE a sweeper minimises

paths:
  output_dir: ${hydra:runtime.output_dir}

hydra:
  run:
    dir: ${paths.results_dir}/runs/${data.name}/${scale.name}/${model.name}-${ablation.name}/seed${seed}
  sweep:
    dir: ${paths.results_dir}/runs
    subdir: ${data.name}/${scale.name}/${model.name}-${ablation.name}/seed${seed}
  job:
    chdir: false
