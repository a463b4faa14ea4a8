"""Digest sidecars: the sha256 of a stage output, recorded once, by the command that wrote it.

Beside every output ``X`` that a provenance chain links (prepared and ORB
stores, checkpoints, training configs, predictions, records, metrics), the
writing command leaves ``X.digest.json``::

    {"path": ..., "size": ..., "mtime_ns": ..., "sha256": "sha256:...",
     "producer": {"command": "orbsfm prepare", "orbsfm": ..., "git_commit": ...},
     "inputs": {"<path>": {"sha256": ..., "size": ..., "mtime_ns": ...}, ...}}

A digest is trusted only while the output's size and modification time are
the ones recorded (DVC's state cache works the same way): a rewritten or
touched output, or a stale sidecar, is hashed again. Snakemake touches every
output file once its job ends (and creates ``.snakemake_timestamp`` inside
directory outputs, which hashes and fingerprints skip), so the first command
that reads an input whose sidecar no longer matches hashes it; when the bytes
still give the recorded digest, it re-stamps the sidecar with the new size and
time (:meth:`DigestBook.digest`): each file is hashed by its producer and once
more by its first reader, and by nobody after. Of a folder (a zarr
store), ``size`` is the total bytes of its files and ``mtime_ns`` a fingerprint
of every file's path, size and modification time (:func:`stat_key`).

The sidecar is written right after its output is renamed into place, and any
earlier sidecar is removed before that rename, both by
:func:`orbsfm.io.atomic.atomic_path` (the sidecar through :class:`Recording`, its
rename hook): a kill between the two leaves an output without a sidecar (hashed
when next needed), never a sidecar that describes other bytes.

``inputs`` records the digests of what the output was made from, taken from
the inputs' own sidecars where those are trusted and hashed otherwise (raw
KITTI folders are hashed once, by ``orbsfm prepare``). ``orbsfm audit``
re-hashes every artifact and checks that each recorded input digest still
holds, so a sidecar edited to match tampered bytes breaks the chain at the
artifact it describes.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from orbsfm.io.atomic import sidecar_path, write_text
from orbsfm.provenance.hashing import SNAKEMAKE_FLAG, content_hash
from orbsfm.provenance.versions import git_commit

__all__ = ["Digest", "DigestBook", "Recording", "producer", "read_sidecar", "sidecar_path", "stat_key",
           "trusted_sidecar", "write_sidecar"]


def stat_key(path: str | Path) -> tuple[int, int]:
    """(size, mtime_ns) of a file. Of a folder: the total size of its files, and in place
    of a time a 60-bit fingerprint of every file's relative path, size and mtime_ns, so a
    file touched, added, removed or renamed anywhere below changes it (stat calls only).

    Raises:
        FileNotFoundError: ``path`` does not exist.
    """
    import hashlib

    p = Path(path)
    st = p.stat()
    if not p.is_dir():
        return st.st_size, st.st_mtime_ns
    size, h = 0, hashlib.sha256()
    for root, dirs, names in os.walk(p, followlinks=True):
        dirs.sort()
        rel = os.path.relpath(root, p)
        for n in sorted(names):
            if n == SNAKEMAKE_FLAG:
                continue
            s = os.stat(os.path.join(root, n))
            size += s.st_size
            h.update(f"{rel}/{n}\0{s.st_size}\0{s.st_mtime_ns}\n".encode())
    return size, int(h.hexdigest()[:15], 16)


def _key(path: str | Path) -> str:
    return os.path.normpath(str(path))


@dataclass
class Digest:
    """One sidecar: an output's digest, its stat at writing, who wrote it and from what."""

    path: str
    size: int
    mtime_ns: int
    sha256: str
    producer: dict[str, Any] = field(default_factory=dict)
    inputs: dict[str, dict[str, Any]] = field(default_factory=dict)

    def to_json(self) -> str:
        return json.dumps({"path": self.path, "size": self.size, "mtime_ns": self.mtime_ns, "sha256": self.sha256,
                           "producer": self.producer, "inputs": self.inputs}, indent=1) + "\n"

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> "Digest":
        return cls(str(data["path"]), int(data["size"]), int(data["mtime_ns"]), str(data["sha256"]),
                   dict(data.get("producer", {})), {str(k): dict(v) for k, v in data.get("inputs", {}).items()})

    def input_digests(self) -> dict[str, str]:
        """{normalised input path: sha256} as the producer saw its inputs."""
        return {_key(p): e["sha256"] for p, e in self.inputs.items()}


def read_sidecar(path: str | Path) -> Digest | None:
    """The sidecar of ``path`` as written, or None when there is none or it cannot be read."""
    side = sidecar_path(path)
    try:
        return Digest.from_mapping(json.loads(side.read_text()))
    except (OSError, ValueError, KeyError, TypeError):
        return None


def trusted_sidecar(path: str | Path, stat: tuple[int, int] | None = None) -> Digest | None:
    """The sidecar of ``path`` if it still describes the bytes there (same size and mtime_ns);
    ``stat``: :func:`stat_key` of ``path`` when the caller has it already."""
    d = read_sidecar(path)
    if d is None:
        return None
    try:
        return d if (stat or stat_key(path)) == (d.size, d.mtime_ns) else None
    except FileNotFoundError:
        return None


class DigestBook:
    """Digests of paths, each found once: from a trusted sidecar, from an input entry of
    another trusted sidecar (raw inputs have no sidecar of their own), or by hashing.

    ``hashed`` and ``hashed_bytes`` count what had to be read (``confirmed``: the
    hashed paths whose bytes matched their sidecar, which is then re-stamped with
    their current stat). ``rehash=True`` ignores every sidecar.
    """

    def __init__(self, rehash: bool = False) -> None:
        self.rehash = rehash
        self._digests: dict[str, str] = {}
        self._known: dict[str, dict[str, Any]] = {}  # input entries of sidecars read so far
        self.sidecars: dict[str, Digest] = {}
        self._stats: dict[str, tuple[int, int]] = {}  # a folder's stat walks it: once a path
        self.hashed: list[str] = []
        self.confirmed: list[str] = []
        self.hashed_bytes = 0

    def _stat(self, key: str) -> tuple[int, int]:
        if key not in self._stats:
            self._stats[key] = stat_key(key)
        return self._stats[key]

    def sidecar(self, path: str | Path) -> Digest | None:
        """The trusted sidecar of ``path`` (its input entries are then known to the book)."""
        key = _key(path)
        if key not in self.sidecars:
            try:
                d = None if self.rehash else trusted_sidecar(key, self._stat(key))
            except FileNotFoundError:
                d = None
            if d is None:
                return None
            self.sidecars[key] = d
            for p, entry in d.inputs.items():
                self._known.setdefault(_key(p), entry)
        return self.sidecars[key]

    def digest(self, path: str | Path) -> str:
        """``sha256:<hex>`` of ``path``."""
        key = _key(path)
        if key in self._digests:
            return self._digests[key]
        d = self.sidecar(key)
        value = d.sha256 if d is not None else None
        if value is None and not self.rehash and key in self._known:
            entry = self._known[key]
            try:
                if self._stat(key) == (entry.get("size"), entry.get("mtime_ns")):
                    value = entry["sha256"]
            except FileNotFoundError:
                pass
        if value is None:
            stat = self._stat(key)
            value = content_hash(key)
            self.hashed.append(key)
            self.hashed_bytes += stat[0]
            if not self.rehash:
                self._confirm(key, value, stat)
        self._digests[key] = value
        return value

    def _confirm(self, key: str, sha: str, stat: tuple[int, int]) -> None:
        """Re-stamp the sidecar of ``key`` with ``stat`` if its recorded digest is ``sha``
        (the same bytes, touched since); the stat is taken before hashing, so a write
        during the hash leaves the sidecar untrusted."""
        d = read_sidecar(key)
        if d is None or d.sha256 != sha:
            return
        d.size, d.mtime_ns = stat
        try:
            write_text(sidecar_path(key), d.to_json())
        except OSError:  # a read-only folder: the next reader hashes again
            return
        self.confirmed.append(key)
        self.sidecars[key] = d
        for p, entry in d.inputs.items():
            self._known.setdefault(_key(p), entry)

    def entry(self, path: str | Path) -> dict[str, Any]:
        """What a consumer records of an input: sha256, size and mtime_ns."""
        sha = self.digest(path)
        size, mtime = self._stat(_key(path))
        return {"sha256": sha, "size": size, "mtime_ns": mtime}


def producer(command: str) -> dict[str, Any]:
    """Who writes a sidecar: the orbsfm command, the package version and the git commit."""
    import orbsfm

    return {"command": command, "orbsfm": orbsfm.__version__, "git_commit": git_commit()}


@dataclass
class Recording:
    """What :func:`orbsfm.io.atomic.atomic_path` needs to leave a sidecar beside its output
    (its :class:`~orbsfm.io.atomic.RenameHook`): the producing command and the input paths
    (their digests are looked up once, in :meth:`entries`, and shared by every output of
    the command)."""

    command: str
    inputs: Iterable[str | Path] = ()
    _entries: dict[str, dict[str, Any]] | None = field(default=None, init=False, repr=False)
    _producer: dict[str, Any] | None = field(default=None, init=False, repr=False)

    def entries(self) -> dict[str, dict[str, Any]]:
        if self._entries is None:
            book = DigestBook()
            self._entries = {str(p): book.entry(p) for p in self.inputs}
        return self._entries

    def producer(self) -> dict[str, Any]:
        if self._producer is None:
            self._producer = producer(self.command)
        return self._producer

    def prepare(self, tmp: Path) -> str:
        """The finished content's digest, before the rename (a folder's hash reads relative
        paths only: the same after it)."""
        return content_hash(tmp)

    def seal(self, out: Path, prepared: str) -> None:
        """Write ``out``'s sidecar, once ``out`` is in place."""
        write_sidecar(out, prepared, self)


def write_sidecar(out: str | Path, sha256: str, recording: Recording) -> None:
    """Write the sidecar of ``out`` (already in place), atomically."""
    size, mtime = stat_key(out)
    d = Digest(str(out), size, mtime, sha256, recording.producer(), recording.entries())
    write_text(sidecar_path(out), d.to_json())
