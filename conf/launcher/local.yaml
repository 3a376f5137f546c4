# @package _global_
# Hydra's basic launcher: the jobs of a multirun one after the other in this process.
