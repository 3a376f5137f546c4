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
  - sweeps: null                    # a study or a seeded table (conf/sweeps/), a multirun
  - optional sweeps/scale: ${sweeps}_${scale}   # the swept values at this scale
  - launcher: local                 # local, joblib (parallel on this machine) or slurm
  - override hydra/job_logging: stdout

seed: 0
threads: null            # torch intra-op threads; null keeps torch's default (all cores)
ckpt_path: null          # start from this checkpoint (must match data and model); a killed run
                         # resumes from its own run folder's last.ckpt without being told
overwrite: false         # true: retrain even if the run folder holds a finished or partial run
optimized_horizon: 100   # the rollout RMSE a sweeper minimises

train:                   # merged with the scene's budget in data/scale/<scene>_<scale>.yaml
  nonfinite: stop        # a NaN/Inf loss or gradient: stop (naming step and batch) or skip the batch

eval:                    # merged with the scene's horizons in data/scale/<scene>_<scale>.yaml
  split: test            # the split rollouts are scored on (the beams also have `sine`, Sec. 5.2)

sweep:                   # how the report aggregates a sweep's runs (set by conf/sweeps/*.yaml)
  x: null                # the swept key on the plot's x axis; null: one row per setting
  label: null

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
