"""A training run's work state (models/{run}/train/) and what it was made from."""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path

from orbsfm.io.atomic import write_text

log = logging.getLogger(__name__)


def fingerprint(options: dict, manifest: Path, stores: list[Path]) -> str:
    """What the work state was trained from: the options, the manifest, and each store's metadata.

    A store's ``zarr.json`` carries its provenance (parameters, sources, creation
    time), so a re-prepared or re-extracted store changes the fingerprint without
    hashing gigabytes of frames.
    """
    import hashlib

    h = hashlib.sha256(json.dumps(options, sort_keys=True).encode())
    h.update(manifest.read_bytes())
    for s in stores:
        h.update(str(s).encode())
        h.update((s / "zarr.json").read_bytes())
    return h.hexdigest()


def fresh_work_state(work: Path, key: str) -> None:
    """Keep the work state only if it was made from the same inputs; else start afresh."""
    stamp = work / "fingerprint.txt"
    if work.exists() and (not stamp.is_file() or stamp.read_text().strip() != key):
        if any(work.iterdir()):
            log.warning("%s: work state from other options or stores; starting afresh", work)
        shutil.rmtree(work)
    work.mkdir(parents=True, exist_ok=True)
    write_text(stamp, key + "\n")
