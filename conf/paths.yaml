# Where things live (every command's config includes this); PROJECT_ROOT is set by the
# package to the repository root.
paths:
  root_dir: ${oc.env:PROJECT_ROOT}
  data_dir: ${paths.root_dir}/data        # generated data sets (git-ignored), cached by config hash
  results_dir: ${paths.root_dir}/results  # tables, figures, run folders under results/runs/
