"""What every store records about how it was made."""

from __future__ import annotations

import datetime as dt
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any, Mapping

import orbsfm


def git_commit() -> str | None:
    repo = Path(orbsfm.__file__).resolve().parent.parent
    try:
        out = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5)
        dirty = subprocess.run(["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    return out.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def provenance(stage: str, parameters: Mapping[str, Any], sources: Mapping[str, str]) -> dict[str, Any]:
    """A JSON-able record: stage, parameters, input paths, code and library versions."""
    import cv2
    import numpy
    import zarr

    return {
        "stage": stage,
        "parameters": dict(parameters),
        "sources": dict(sources),
        "orbsfm_version": orbsfm.__version__,
        "git_commit": git_commit(),
        "command": sys.argv,
        "created_utc": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        "host": platform.node(),
        "versions": {"python": platform.python_version(), "numpy": numpy.__version__,
                     "opencv": cv2.__version__, "zarr": zarr.__version__},
    }
