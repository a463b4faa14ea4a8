"""The command line starts itself again under tcmalloc (orbsfm/cli/allocator.py)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from orbsfm.cli import allocator
from orbsfm.cli.allocator import LIBRARY, find_tcmalloc, preload_value
from orbsfm.errors import InvalidValueError

REPO = Path(__file__).resolve().parents[1]
LIB = Path("/opt/lib") / LIBRARY


def test_preload_value_adds_the_library_once_and_only_when_asked():
    assert preload_value({}, LIB) == str(LIB)
    assert preload_value({"ORBSFM_ALLOCATOR": "tcmalloc"}, LIB) == str(LIB)
    assert preload_value({"LD_PRELOAD": "libfoo.so"}, LIB) == f"{LIB}:libfoo.so"  # the user's stays, after it
    assert preload_value({"ORBSFM_ALLOCATOR": "system"}, LIB) is None
    assert preload_value({}, None) is None  # not installed: run as started
    # already under an allocator (the restarted process itself): never a second restart
    assert preload_value({"LD_PRELOAD": str(LIB)}, LIB) is None
    assert preload_value({"LD_PRELOAD": "/usr/lib/libjemalloc.so.2"}, LIB) is None
    with pytest.raises(InvalidValueError, match="ORBSFM_ALLOCATOR must be one of tcmalloc, system, got 'jemalloc'"):
        preload_value({"ORBSFM_ALLOCATOR": "jemalloc"}, LIB)


def test_find_tcmalloc_prefers_the_environments_copy_and_a_conda_one_takes_only_its_own(tmp_path):
    system = tmp_path / "usr_lib"
    system.mkdir()
    venv, conda = tmp_path / "venv", tmp_path / "conda"
    (venv / "lib").mkdir(parents=True)
    (conda / "conda-meta").mkdir(parents=True)
    assert find_tcmalloc(venv, [system]) is None
    (system / LIBRARY).write_bytes(b"")
    assert find_tcmalloc(venv, [system]) == system / LIBRARY
    assert find_tcmalloc(conda, [system]) is None  # the system's would load the system's libstdc++ first
    for prefix in (venv, conda):
        (prefix / "lib").mkdir(exist_ok=True)
        (prefix / "lib" / LIBRARY).write_bytes(b"")
        assert find_tcmalloc(prefix, [system]) == prefix / "lib" / LIBRARY


def test_main_restarts_only_when_run_as_a_program(monkeypatch, tmp_path):
    from orbsfm.cli import main as cli

    calls = []
    monkeypatch.setattr(allocator, "restart_under_allocator", lambda: calls.append(1))
    monkeypatch.setattr(sys, "argv", ["orbsfm", "check-config", str(REPO / "config" / "config.yaml")])
    assert cli.main() == 0
    assert calls == [1]
    assert cli.main(["check-config", str(REPO / "config" / "config.yaml")]) == 0  # called as a function
    assert calls == [1]


def test_a_bad_allocator_choice_is_one_line_naming_the_variable(monkeypatch, capsys):
    from orbsfm.cli import main as cli

    monkeypatch.setenv("ORBSFM_ALLOCATOR", "fast")
    monkeypatch.setattr(sys, "argv", ["orbsfm", "check-config", str(REPO / "config" / "config.yaml")])
    assert cli.main() == 2
    err = capsys.readouterr().err
    assert err == ("orbsfm check-config: error: ORBSFM_ALLOCATOR must be one of tcmalloc, system, "
                   "got 'fast'\n")


PROBE = ("import os; from orbsfm.cli.allocator import restart_under_allocator; restart_under_allocator(); "
         "maps = open('/proc/self/maps').read(); print(os.getpid(), 'libtcmalloc' in maps, "
         "os.environ.get('LD_PRELOAD', ''))")


@pytest.mark.skipif(find_tcmalloc() is None, reason=f"{LIBRARY} is not installed (Debian: libtcmalloc-minimal4; "
                                                    "`make test` installs it where it can)")
@pytest.mark.parametrize("choice", ["tcmalloc", "system"])
def test_the_restarted_process_runs_under_tcmalloc_with_the_same_pid(choice):
    env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
    env["ORBSFM_ALLOCATOR"] = choice
    p = subprocess.Popen([sys.executable, "-c", PROBE], env=env, stdout=subprocess.PIPE, text=True, cwd=REPO)
    out, _ = p.communicate(timeout=60)
    assert p.returncode == 0
    pid, mapped, preload = out.split(" ", 2)
    assert int(pid) == p.pid  # exec, not a child: signals and Snakemake's job control see one process
    if choice == "tcmalloc":
        assert (mapped, preload.strip()) == ("True", str(find_tcmalloc()))
    else:
        assert (mapped, preload.strip()) == ("False", "")
