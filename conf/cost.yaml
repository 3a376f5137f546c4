# `python -m src.cost data=<scene> [scale=default]`: error against run time. The reference
# solver replays the test split's forcing at the variants below; every finished table run of
# the scene (results/runs/<scene>/<scale>/) goes beside them with its training time, rollout
# time per step and rollout RMSE. Writes results/<scene>/cost[_<scale>].{md,csv,png}.
defaults:
  - paths
  - data: elastic_beam
  - scale: default
  - scale/${data}/${scale}
  - _self_
  - override hydra/job_logging: stdout
  - override hydra/hydra_logging: none

split: test              # the trajectories every method is scored on
reference: finest        # the variant the solver's own errors are measured against
timing_seconds: 3.0      # a variant's replay repeats until this much time is spent; the fastest counts
# Each variant: `courant` replaces data.solver.courant (the substep as a fraction of the
# stable limit; null keeps the data's), `mesh` scales every key of data.resolution (rounded,
# at least 1). The explicit scheme cannot step much coarser than the data's substep (0.8 of
# its limit), so coarser meshes are where the solver can buy speed with accuracy.
variants:
  finest: {courant: 0.2, mesh: 1.0}
  data: {courant: null, mesh: 1.0}          # how the test data were made
  near_limit: {courant: 0.95, mesh: 1.0}
  mesh_half: {courant: null, mesh: 0.5}
  mesh_quarter: {courant: null, mesh: 0.25}
plot_horizons: 3         # panels: this many report horizons, the shortest to the longest

hydra:
  run:
    dir: .
  output_subdir: null    # not a run: no run folder
