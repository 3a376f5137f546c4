# The real MeshGraphNets FLAGSIMPLE data set (paper Sec. 4.4, Table 6: a flag pinned along one
# edge, waving in the wind; ArcSim ground truth), read from its TFRecord files without TensorFlow
# and converted once per split into this harness's HDF5 format (src/scenes/flag_simple.py), with
# the fields of the generated `cloth` scene. Sizes per scale are in scale/flag_simple/*.yaml.
name: flag_simple
scene: flag_simple
source_dir: null            # mandatory: the folder with meta.json and the .tfrecord files (not shipped)
edge_forces: false          # forces act in triangles, not along edges: Baseline III is not defined
report:
  table: table6             # the paper's table for this scene
  title: One-step and multi-step displacement prediction error for the cloth
  unit: 1.0e-3              # errors are shown in multiples of this (as in the paper)
steps: null                 # frames kept per trajectory, the first ones; null = meta.json's trajectory_length
splits:                     # the source file of each split, and how many of its records (the first ones)
  train: {file: train.tfrecord, trajectories: null}   # null = every record in the file
  valid: {file: valid.tfrecord, trajectories: null}
  test: {file: test.tfrecord, trajectories: null}
