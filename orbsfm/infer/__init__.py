"""Inference: relative poses of consecutive frames, chained into trajectories."""
