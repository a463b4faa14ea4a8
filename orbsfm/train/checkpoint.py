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
    (with ``record``, its digest sidecar beside it: :mod:`orbsfm.provenance.sidecars`).

    torch.save writes to a Python file object, not to a path: given a path, torch's own
    writer turns a full disk into "unexpected pos 576 vs 534", which names neither the
    file nor the cause; through the file object, Python's ENOSPC reaches the atomic
    writer, which names both.
    """
    import torch

    with atomic_path(path, record) as tmp, open(tmp, "wb") as f:
        torch.save(state, f)


def check_records(path: Path) -> None:
    """Check every record of a checkpoint against the CRC-32 its zip archive holds.

    torch.load reads a tensor's bytes without that check, so a flipped byte in the
    weights would load as other weights; zipfile's check reads the file once more
    (+0.15 s a 200 MB checkpoint, 1.9x a bare torch.load: docs/BENCHMARKS.md, "Faults").
    A file that is not a zip archive is left to torch.load (older formats carry no
    checksum)."""
    import zipfile

    try:
        with zipfile.ZipFile(path) as z:
            bad = z.testzip()
    except (zipfile.BadZipFile, OSError, EOFError, ValueError):
        return
    except Exception as e:  # zlib.error: a record that does not even decompress
        raise InputError(path, f"checkpoint is damaged ({describe(e)})") from None
    if bad is not None:
        raise InputError(path, f"checkpoint is damaged: its record {bad} fails its CRC-32 check")


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    import torch

    path = Path(path)
    if not path.is_file():
        raise InputError(path, "checkpoint does not exist")
    check_records(path)
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # a truncated or foreign file
        raise InputError(path, f"not a readable orbsfm checkpoint ({describe(e)})") from None
