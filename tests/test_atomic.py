"""orbsfm.io.atomic: a writer killed mid-write leaves nothing that passes as complete."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from orbsfm.io.atomic import atomic_directory, atomic_path, temporary_sibling, write_text, write_texts

# writes the first half of a file, says so on stdout, then waits to be killed
_SLOW_WRITER = """
import sys, time
from orbsfm.io.atomic import atomic_path
with atomic_path(sys.argv[1]) as tmp, open(tmp, "w") as f:
    f.write("x" * 1000)
    f.flush()
    print("half", flush=True)
    time.sleep(60)
    f.write("y" * 1000)
"""


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_a_killed_writer_leaves_the_old_file_or_none(tmp_path, sig):
    for previous in (None, "old complete content\n"):
        out = tmp_path / f"table-{sig.name}-{previous is not None}.csv"
        if previous is not None:
            out.write_text(previous)
        proc = subprocess.Popen([sys.executable, "-c", _SLOW_WRITER, str(out)], stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "half"
        os.kill(proc.pid, sig)
        proc.wait(timeout=30)
        assert proc.returncode != 0
        if previous is None:
            assert not out.exists()
        else:
            assert out.read_text() == previous
        # the half-written content sits only under the temporary name, never the target's
        leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(f".{out.name}.tmp-")]
        assert leftovers in ([], [temporary_sibling(out, proc.pid).name])
        for name in leftovers:
            (tmp_path / name).unlink()


def test_an_exception_leaves_the_target_as_it_was_and_no_temporary(tmp_path):
    out = tmp_path / "record.h5"
    out.write_text("before")
    with pytest.raises(RuntimeError, match="boom"):
        with atomic_path(out) as tmp:
            tmp.write_text("half")
            raise RuntimeError("boom")
    assert out.read_text() == "before"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["record.h5"]


def test_folders_replace_folders_and_files_land_whole(tmp_path):
    store = tmp_path / "sub" / "a.zarr"
    for content in ("one", "two"):
        with atomic_directory(store) as tmp:
            tmp.mkdir()
            (tmp / "chunk").write_text(content)
        assert (store / "chunk").read_text() == content
        assert sorted(p.name for p in store.parent.iterdir()) == ["a.zarr"]
    write_text(tmp_path / "x.txt", "hello\n")
    assert (tmp_path / "x.txt").read_text() == "hello\n"
    with pytest.raises(FileNotFoundError, match="produced nothing"):
        with atomic_path(tmp_path / "never.txt"):
            pass


def test_a_set_of_files_appears_together_or_not_at_all(tmp_path):
    a, b = tmp_path / "t.csv", tmp_path / "t.md"
    write_texts({a: "csv", b: "md"})
    assert (a.read_text(), b.read_text()) == ("csv", "md")


    with pytest.raises(TypeError):
        write_texts({a: "new csv", b: 3})  # the second file fails: neither is replaced
    assert (a.read_text(), b.read_text()) == ("csv", "md")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv", "t.md"]


def test_a_terminated_command_removes_its_temporary_and_leaves_no_output(tmp_path):
    """SIGTERM (what scancel sends first) reaches the atomic writer as an exception."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "out.txt"
    code = ("import sys, time; from orbsfm.cli.main import _terminated; import signal; "
            "signal.signal(signal.SIGTERM, _terminated); from orbsfm.io.atomic import atomic_path\n"
            f"with atomic_path({str(out)!r}) as tmp:\n"
            "    tmp.write_text('half'); print('writing', flush=True); time.sleep(60)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == 143
    time.sleep(0.1)
    assert list(tmp_path.iterdir()) == []


def test_the_folder_lock_holds_other_threads_apart_and_lets_its_own_thread_back_in(tmp_path):
    """Two threads of one process renaming into one folder take turns (the flock alone would let
    both in: it is the process's), and a thread already inside may enter again (its sidecar)."""
    import threading

    from orbsfm.io.atomic import _folder_lock

    inside, release, b_entered, order = threading.Event(), threading.Event(), threading.Event(), []

    def a():
        with _folder_lock(tmp_path):
            with _folder_lock(tmp_path):  # re-entered by the same thread: no wait
                order.append("a in")
                inside.set()
                release.wait(30)
                order.append("a out")

    def b():
        inside.wait(30)
        with _folder_lock(tmp_path):
            order.append("b in")
            b_entered.set()

    ta, tb = threading.Thread(target=a), threading.Thread(target=b)
    ta.start()
    tb.start()
    assert inside.wait(30)
    assert not b_entered.wait(0.5), order  # B waits while A holds the folder
    release.set()
    ta.join(30)
    tb.join(30)
    assert not ta.is_alive() and not tb.is_alive()
    assert order == ["a in", "a out", "b in"]
    with _folder_lock(tmp_path):  # nothing is left held
        pass


def test_a_write_removes_the_temporaries_of_dead_writers_on_this_host_only(tmp_path):
    """A writer killed outright leaves its temporary; the next writer of the same file removes
    it once that process is gone, and leaves a live writer's and another host's."""
    import subprocess
    import sys

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "out.txt"
    left = temporary_sibling(out, dead.pid)
    live = temporary_sibling(out, os.getppid())
    other_host = out.with_name(f".{out.name}.tmp-another-host-{dead.pid}")
    other_file = temporary_sibling(tmp_path / "other.txt", dead.pid)
    for p in (left, live, other_host, other_file):
        p.write_text("half")
    write_text(out, "whole")
    assert out.read_text() == "whole"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [out.name, live.name, other_host.name, other_file.name])
