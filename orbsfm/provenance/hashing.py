"""Content hashes of files and folders (zarr stores, raw image folders)."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

CHUNK = 1 << 20
#: Snakemake's mtime carrier inside directory() outputs, created and touched after each job:
#: not content, so neither hashes nor stat fingerprints read it
SNAKEMAKE_FLAG = ".snakemake_timestamp"


def _file_digest(path: Path, h: "hashlib._Hash") -> None:
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(CHUNK), b""):
            h.update(block)


def content_hash(path: str | Path) -> str:
    """``sha256:<hex>`` of a file's bytes, or of a folder's files.

    A folder's hash covers every file below it (hidden ones included, links
    followed; Snakemake's ``.snakemake_timestamp`` flag excepted), in sorted
    order of their relative paths, each as its path, its size and its bytes:
    renaming, adding or removing a file changes it, and so does any byte of any
    file. Modification times are not part of it.

    Raises:
        FileNotFoundError: ``path`` does not exist.
    """
    p = Path(path)
    h = hashlib.sha256()
    if p.is_file():
        _file_digest(p, h)
        return "sha256:" + h.hexdigest()
    if not p.is_dir():
        raise FileNotFoundError(f"{p}: no such file or folder")
    files = []
    for root, dirs, names in os.walk(p, followlinks=True):
        dirs.sort()
        files += [Path(root, n) for n in names if n != SNAKEMAKE_FLAG]
    for f in sorted(files, key=lambda q: q.relative_to(p).as_posix()):
        rel = f.relative_to(p).as_posix().encode()
        h.update(len(rel).to_bytes(4, "little") + rel + f.stat().st_size.to_bytes(8, "little"))
        _file_digest(f, h)
    return "sha256:" + h.hexdigest()
