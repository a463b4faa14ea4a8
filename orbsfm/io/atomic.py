"""Atomic writes: every stage output appears whole or not at all.

One helper for files and folders. The content goes to a temporary sibling
(``.{name}.tmp-{host}-{pid}``, so two processes never share one), which is
renamed onto the target only when the writer returns; on any exception the
target is untouched and the temporary is removed. A process killed outright
(SIGKILL, a node lost) cannot remove its temporary: the next writer of the
same target on the same host removes those whose process is gone. Files are
fsynced before the rename and the folder entry after it, so a power cut
cannot leave a renamed but empty file either. Folders (zarr stores of many
chunks) are renamed without a per-file fsync: a crashed store is recognised
by its missing ``complete`` attribute instead.

Faults a long run meets are named, never half-done:

- **A full disk** (or quota): the writer's error becomes
  :class:`~orbsfm.errors.OutputError` naming the target and "no space left on
  the device"; the temporary is removed and the previous output stays as it was.
- **Two writers of one target at once** (two commands, or a rerun beside a
  stale job): each writes its own temporary; the rename, the removal of the
  older sidecar and the writing of the new one happen under an exclusive
  ``flock`` of the target's folder, so the last writer's output and its sidecar
  stand, whole and matching, and never a mixture.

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
import errno
import os
import re
import shutil
import socket
import threading
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, Protocol

from orbsfm.errors import OrbsfmError, OutputError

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


def _host() -> str:
    return re.sub(r"[^A-Za-z0-9_.]", "_", socket.gethostname()) or "host"


def temporary_sibling(out: Path, pid: int | None = None) -> Path:
    """The temporary name beside ``out`` that this process (or process ``pid`` of this host)
    writes first."""
    return out.with_name(f".{out.name}.tmp-{_host()}-{os.getpid() if pid is None else pid}")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def remove_stale_temporaries(out: Path) -> list[Path]:
    """Remove the temporaries of ``out`` that writers on this host left when killed outright
    (their process no longer exists); return what was removed. Another host's are left:
    whether its writer lives cannot be told from here."""
    pattern = re.compile(rf"^\.{re.escape(out.name)}\.tmp-{re.escape(_host())}-(\d+)$")
    removed = []
    try:
        siblings = list(out.parent.iterdir())
    except OSError:
        return removed
    for p in siblings:
        m = pattern.match(p.name)
        if m and int(m.group(1)) != os.getpid() and not _alive(int(m.group(1))):
            _remove(p)
            removed.append(p)
    return removed


NO_SPACE = (errno.ENOSPC, errno.EDQUOT)


def disk_full(e: BaseException) -> bool:
    """Whether ``e`` (or an error it was raised from) says the device or quota is full.
    Libraries that wrap the OSError keep at least its words."""
    seen = 0
    while e is not None and seen < 8:
        if isinstance(e, OSError) and e.errno in NO_SPACE:
            return True
        text = str(e)
        if "No space left on device" in text or "Disk quota exceeded" in text:
            return True
        e, seen = e.__cause__ or e.__context__, seen + 1
    return False


def _free_bytes(folder: Path) -> str:
    try:
        st = os.statvfs(folder)
    except OSError:
        return "unknown"
    free = st.f_bavail * st.f_frsize
    for unit in ("bytes", "KiB", "MiB", "GiB"):
        if free < 1024 or unit == "GiB":
            return f"{free:.0f} {unit}" if unit == "bytes" else f"{free:.1f} {unit}"
        free /= 1024
    return "unknown"


_folder_locks: dict[str, threading.RLock] = {}  # one per folder: threads of this process take turns
_folder_locks_guard = threading.Lock()
_depth: dict[str, int] = {}  # how deep the thread that holds a folder's RLock is in it


@contextlib.contextmanager
def _folder_lock(folder: Path) -> Iterator[None]:
    """An exclusive lock of ``folder`` against other threads (a per-folder ``RLock``) and
    other processes (a ``flock`` of the folder's descriptor: Linux locks it like a file's).
    Re-entrant within a thread: the sidecar written inside the lock is itself an atomic write
    in the same folder, and a second flock of another descriptor would wait on the first for
    ever. Where the file system has no such locks, only the threads are held apart."""
    import fcntl

    key = os.path.realpath(folder)
    with _folder_locks_guard:
        lock = _folder_locks.setdefault(key, threading.RLock())
    with lock:
        depth = _depth.get(key, 0)  # only the thread holding ``lock`` reads or writes this key
        _depth[key] = depth + 1
        try:
            if depth:
                yield
                return
            try:
                fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
            except OSError:
                yield
                return
            try:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX)
                except OSError:
                    pass
                yield
            finally:
                os.close(fd)  # closing releases the lock
        finally:
            if depth:
                _depth[key] = depth
            else:
                del _depth[key]


_held: dict[str, int] = {}


def _hold_for_tests(out: Path) -> None:
    """Fault injection for the kill tests: with ``ORBSFM_HOLD_BEFORE_RENAME`` set to
    ``SUFFIX`` or ``SUFFIX@N``, the N-th (default first) writer whose target path ends
    with SUFFIX says so on stderr and waits, its content written and not yet renamed,
    to be killed. Unset (always, outside the tests), it costs one dictionary look-up."""
    spec = os.environ.get("ORBSFM_HOLD_BEFORE_RENAME")
    if not spec:
        return
    suffix, _, nth = spec.partition("@")
    if not str(out).endswith(suffix):
        return
    _held[suffix] = _held.get(suffix, 0) + 1
    if _held[suffix] != int(nth or 1):
        return
    import sys
    import time

    print(f"orbsfm: holding {out} before its rename (ORBSFM_HOLD_BEFORE_RENAME)", file=sys.stderr, flush=True)
    while True:
        time.sleep(60)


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
    on an exception it is removed and ``out`` is left as it was (a full disk
    raises :class:`~orbsfm.errors.OutputError` naming ``out``). With ``record``
    (a :class:`RenameHook`), the content is hashed before the rename and the
    digest sidecar written after it (:mod:`orbsfm.provenance.sidecars`).
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(out)
    tmp = temporary_sibling(out)
    _remove(tmp)
    existed = out.exists()
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"{out}: the writer produced nothing at {tmp}")
        if tmp.is_file():
            _fsync(tmp)
        prepared = None if record is None else record.prepare(tmp)
        _hold_for_tests(out)
        with _folder_lock(out.parent):
            sidecar_path(out).unlink(missing_ok=True)  # an older output's digest goes first
            if out.is_dir() and not out.is_symlink():
                shutil.rmtree(out)
            os.replace(tmp, out)
            _fsync(out.parent)
            if record is not None:
                record.seal(out, prepared)
    except BaseException as e:
        _remove(tmp)
        if isinstance(e, OrbsfmError) or not disk_full(e):
            raise
        kept = "the previous output is left as it was" if existed and out.exists() else "nothing was written"
        raise OutputError(out, f"no space left on the device ({_free_bytes(out.parent)} free); {kept}") from None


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
