# The real MeshGraphNets FLAGSIMPLE data set (paper Sec. 4.4, Table 6: a flag pinned along one
# edge, waving in the wind; ArcSim ground truth), read from its TFRecord files without TensorFlow
# and converted once per split into this harness's HDF5 format (src/scenes/flag_simple.py), with
# the fields of the generated `cloth` scene. Sizes per scale are in data/scale/flag_simple_*.yaml.
name: flag_simple
scene: flag_simple
source_dir: null            # mandatory: the folder with meta.json and the .tfrecord files (not shipped)
edge_forces: false          # forces act in triangles, not along edges: Baseline III is not defined
inputs:                     # what each model sees (Table A3), names from src/graphs/mesh.py
  piers:                    # velocity and node type; the wind is not an input (as in MeshGraphNets)
    node: [velocity, node_type]
    force: []
    edge: [mesh_edge, world_edge]   # (u_ij, |u_ij|, x_ij, |x_ij|)
    globals: []
  baseline1:
    node: [velocity, node_type]
    force: []
    edge: [mesh_edge, world_edge]
    globals: []
report:
  table: table6             # the paper's table for this scene
  title: One-step and multi-step displacement prediction error for the cloth
  unit: 1.0e-3              # errors are shown in multiples of this (as in the paper)
steps: null                 # frames kept per trajectory, the first ones; null = meta.json's trajectory_length
splits:                     # the source file of each split, and how many of its records (the first ones)
  train: {file: train.tfrecord, trajectories: null}   # null = every record in the file
  valid: {file: valid.tfrecord, trajectories: null}
  test: {file: test.tfrecord, trajectories: null}
