"""Atomic writes: every stage output appears whole or not at all.

One helper for files and folders. The content goes to a temporary sibling
(``.{name}.tmp-{pid}``, so two processes never share one), which is renamed
onto the target only when the writer returns; on any exception, a kill
included, the target is untouched and the temporary is removed where Python
still runs. Files are fsynced before the rename and the folder entry after it,
so a power cut cannot leave a renamed but empty file either. Folders (zarr
stores of many chunks) are renamed without a per-file fsync: a crashed store
is recognised by its missing ``complete`` attribute instead.

Beside an output may lie its sidecar, ``{out}.digest.json``, which describes its
bytes (:mod:`orbsfm.provenance.sidecars`). Every rename removes the older one
first, so that none ever describes other bytes. Given a :class:`RenameHook`
(a :class:`orbsfm.provenance.sidecars.Recording`), the writer lets it look at the
finished content before the rename (to hash it) and seal the output after it (to
write the new sidecar). This module knows the sidecar's name, not its content:
provenance sits above the writers and is called by them through the hook.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, Protocol

SIDECAR_SUFFIX = ".digest.json"


class RenameHook(Protocol):
    """What a writer calls around the rename: :meth:`prepare` on the finished temporary
    (before), :meth:`seal` on the output in place with what ``prepare`` returned (after)."""

    def prepare(self, tmp: Path) -> Any: ...

    def seal(self, out: Path, prepared: Any) -> None: ...


def sidecar_path(path: str | Path) -> Path:
    """Where the digest sidecar of ``path`` lives: ``{path}.digest.json`` beside it."""
    p = Path(path)
    return p.with_name(p.name + SIDECAR_SUFFIX)


def temporary_sibling(out: Path) -> Path:
    """The temporary name beside ``out`` that this process writes first."""
    return out.with_name(f".{out.name}.tmp-{os.getpid()}")


def _fsync(path: Path) -> None:
    flags = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) if path.is_dir() else os.O_RDONLY
    fd = os.open(path, flags)
    try:
        os.fsync(fd)
    except OSError:  # some file systems cannot fsync a folder; the rename is still atomic
        pass
    finally:
        os.close(fd)


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_path(out: str | Path, record: RenameHook | None = None) -> Iterator[Path]:
    """Yield a temporary path to write ``out``'s content to (a file, or a folder to create).

    On success the temporary replaces ``out`` (a folder replaces a folder);
    on an exception it is removed and ``out`` is left as it was. With
    ``record`` (a :class:`RenameHook`), the content is hashed before the rename
    and the digest sidecar written after it (:mod:`orbsfm.provenance.sidecars`).
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_sibling(out)
    _remove(tmp)
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"{out}: the writer produced nothing at {tmp}")
        if tmp.is_file():
            _fsync(tmp)
        prepared = None if record is None else record.prepare(tmp)
        sidecar_path(out).unlink(missing_ok=True)  # an older output's digest goes first
        if out.is_dir() and not out.is_symlink():
            shutil.rmtree(out)
        os.replace(tmp, out)
        _fsync(out.parent)
        if record is not None:
            record.seal(out, prepared)
    except BaseException:
        _remove(tmp)
        raise


def atomic_directory(out: str | Path, record: RenameHook | None = None
                     ) -> contextlib.AbstractContextManager[Path]:
    """:func:`atomic_path` for a folder: yields the temporary folder's path (not yet created)."""
    return atomic_path(out, record)


def write_text(out: str | Path, text: str, record: RenameHook | None = None) -> None:
    """Write ``text`` to ``out`` atomically (with its digest sidecar, given ``record``)."""
    with atomic_path(out, record) as tmp:
        tmp.write_text(text)


def write_bytes(out: str | Path, data: bytes) -> None:
    """Write ``data`` to ``out`` atomically."""
    with atomic_path(out) as tmp:
        tmp.write_bytes(data)


def write_texts(files: Mapping[str | Path, str]) -> None:
    """Write several files, renaming them only once every one is written: no half set."""
    with contextlib.ExitStack() as stack:
        tmps = [(stack.enter_context(atomic_path(path)), text) for path, text in files.items()]
        for tmp, text in tmps:
            tmp.write_text(text)
