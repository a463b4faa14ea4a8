"""Checkpoints: written atomically, read with ``weights_only=True``."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from orbsfm.errors import InputError, describe
from orbsfm.io.atomic import atomic_path

if TYPE_CHECKING:
    from orbsfm.provenance.sidecars import Recording


def save_checkpoint(path: str | Path, state: dict[str, Any], record: "Recording | None" = None) -> None:
    """torch.save to a temporary sibling, then rename: a kill never leaves half a file
    (with ``record``, its digest sidecar beside it: :mod:`orbsfm.provenance.sidecars`)."""
    import torch

    with atomic_path(path, record) as tmp:
        torch.save(state, tmp)


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    import torch

    path = Path(path)
    if not path.is_file():
        raise InputError(path, "checkpoint does not exist")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # a truncated or foreign file
        raise InputError(path, f"not a readable orbsfm checkpoint ({describe(e)})") from None
