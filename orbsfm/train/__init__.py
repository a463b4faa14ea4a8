"""Training (paper sections III-A to III-D): options, sampler, checkpoints, the Trainer."""
