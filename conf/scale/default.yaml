# Sizes that finish in minutes on a 2-core laptop CPU and still show the paper's effects.
name: default
