# @package _global_
# Table 6: Piers and Baselines I-II on the cloth (our generated flag), beside the linear
# oracle. With the real data:
# python -m src.run experiment=table6 data=flag_simple data.source_dir=<FLAGSIMPLE folder>
defaults:
  - override /data: cloth
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      model: piers,baseline1,linear_oracle
      ablation: none,zero_hidden
