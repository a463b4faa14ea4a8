"""tcmalloc under every ``orbsfm`` command: the same numbers, faster.

A training step allocates and frees thousands of small tensors; under
gperftools' tcmalloc instead of glibc's malloc it takes 0.93x the time, with
bit-identical weights (docs/BENCHMARKS.md, "tcmalloc under every command").
A process's malloc is fixed when it starts, so the command line, run as a
program, starts itself again with the library in ``LD_PRELOAD``, as PyTorch's
CPU launcher (``torch.backends.xeon.run_cpu``) does; the PID stays, so signals
and Snakemake's job control see one process. The restart costs a light command
(``check-config``) about 0.1 s; a training saves 10-20 s.

``ORBSFM_ALLOCATOR``: ``tcmalloc`` (the default; used where the library is
installed, e.g. Debian's ``libtcmalloc-minimal4`` or conda-forge's
``gperftools``, and skipped where it is not) or ``system`` (glibc's malloc).

``python -m orbsfm.cli.allocator`` prints the ``LD_PRELOAD`` a process should
start with (the current one where nothing is to add): the Makefile starts the
tests with it.
"""

from __future__ import annotations

import os
import sys
import sysconfig
from collections.abc import Mapping
from pathlib import Path

from orbsfm.errors import InvalidValueError

ENV = "ORBSFM_ALLOCATOR"
CHOICES = ("tcmalloc", "system")
LIBRARY = "libtcmalloc_minimal.so.4"
# tcmalloc reports every allocation above 1 GiB on stderr; paper-scale batches make them
LARGE_ALLOC_REPORT = ("TCMALLOC_LARGE_ALLOC_REPORT_THRESHOLD", str(1 << 40))


def system_library_dirs() -> list[Path]:
    """Where Debian, Fedora and a local build install shared libraries."""
    multiarch = sysconfig.get_config_var("MULTIARCH") or ""
    dirs = [Path("/usr/lib") / multiarch, Path("/lib") / multiarch] if multiarch else []
    return dirs + [Path("/usr/lib64"), Path("/usr/lib"), Path("/usr/local/lib")]


def find_tcmalloc(prefix: str | Path = sys.prefix, system_dirs: list[Path] | None = None) -> Path | None:
    """The tcmalloc library this interpreter can preload, or None.

    The environment's own copy first (``{prefix}/lib``). A conda interpreter
    takes that one only: the system's links the system's libstdc++, which,
    loaded first, would hide the newer one that conda's packages need.
    """
    own = Path(prefix) / "lib" / LIBRARY
    if own.is_file():
        return own
    if (Path(prefix) / "conda-meta").is_dir():
        return None
    for d in system_library_dirs() if system_dirs is None else system_dirs:
        if (d / LIBRARY).is_file():
            return d / LIBRARY
    return None


def preload_value(environ: Mapping[str, str], library: Path | None) -> str | None:
    """The ``LD_PRELOAD`` to start again with, or None to run as started.

    None with ``ORBSFM_ALLOCATOR=system``, off Linux, without the library, or
    when ``LD_PRELOAD`` already names an allocator (tcmalloc or jemalloc: the
    process runs under it, so the command never starts itself twice).
    """
    choice = environ.get(ENV, "tcmalloc")
    if choice not in CHOICES:
        raise InvalidValueError(f"{ENV} must be one of {', '.join(CHOICES)}, got {choice!r}")
    current = environ.get("LD_PRELOAD", "")
    if choice == "system" or not sys.platform.startswith("linux") or library is None:
        return None
    if "tcmalloc" in current or "jemalloc" in current:
        return None
    return f"{library}:{current}" if current else str(library)


def restart_under_allocator() -> None:
    """Replace this process with the same command under tcmalloc, when :func:`preload_value` says so.

    Call it only from a process started as the command line (``sys.orig_argv`` is
    its whole command); it returns when there is nothing to do.
    """
    value = preload_value(os.environ, find_tcmalloc())
    if value is None:
        return
    env = {**os.environ, "LD_PRELOAD": value}
    env.setdefault(*LARGE_ALLOC_REPORT)
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, sys.orig_argv, env)


if __name__ == "__main__":
    print(preload_value(os.environ, find_tcmalloc()) or os.environ.get("LD_PRELOAD", ""))
