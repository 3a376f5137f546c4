# Lightning's DDP: one process per device (GPUs, or CPU processes talking over gloo), on
# one node or several. Locally (a single run, not -m) Lightning starts the other processes
# itself; on a cluster, launcher=slurm starts one task per GPU and Lightning reads SLURM's
# environment. Each step sees devices x num_nodes x model.batch_size windows: an epoch's
# train.val_every batches are shared out over the processes. Every process validates on
# the whole validation split, so all agree on the best checkpoint.
defaults:
  - default
strategy: ddp
accelerator: auto
devices: 2
num_nodes: 1
use_distributed_sampler: false   # src/data/datamodule.py EpochSampler shards its epochs itself
