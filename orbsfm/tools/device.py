"""Which device a stage runs on, chosen one way everywhere."""

from __future__ import annotations


def pick_device(name: str | None = None):
    """``torch.device(name)``, or CUDA when present and no name is given, else the CPU."""
    import torch

    return torch.device(name or ("cuda" if torch.cuda.is_available() else "cpu"))
