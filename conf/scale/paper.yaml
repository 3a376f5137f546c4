# The paper's sizes (Sec. 4, Tables A1-A3): for a GPU or a cluster.
name: paper
