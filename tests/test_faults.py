"""What a misbehaving machine does to a user's work: a full disk, corrupt bytes, two writers.

The commands run in-process (``orbsfm.cli.main.main``) on the tiny run of the
``good`` fixture; the full-disk cases write to a 256 MiB tmpfs of their own
(root only: they skip, saying so, elsewhere). The killed DAG and read-only
datasets are tests/test_workflow.py's, with the table's full disk.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import zarr

from conftest import first_chunk
from orbsfm.cli.main import main
from orbsfm.io.atomic import SIDECAR_SUFFIX

ORB_ARGS = ["--nlevels", "3", "--edge-threshold", "8", "--patch-size", "15"]


def snapshot(folder: Path) -> dict[str, str]:
    """{relative path: sha256} of every file below ``folder`` but the filler; a sidecar's
    entry is its name only (it records the output's mtime, which a rewrite changes)."""
    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and p.name != "filler":
            rel = str(p.relative_to(folder))
            out[rel] = "sidecar" if p.name.endswith(SIDECAR_SUFFIX) else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def one_error_line(capsys) -> str:
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


def _commands(g, d: Path) -> dict[str, list[str]]:
    """The writing commands with their outputs on the small disk ``d``."""
    ck, prep, orb = str(g["checkpoint"]), str(g["prep"]), str(g["orb"])
    odo = str(g["trees"]["kitti_odometry"])
    return {
        "prepare": ["prepare", "kitti-odometry", "--root", odo, "--sequence", "00", "--size", "128x64",
                    "--out", str(d / "00.zarr")],
        "orb": ["orb", "--store", prep, "--out", str(d / "00_orb.zarr"), *ORB_ARGS],
        "infer": ["infer", "--checkpoint", ck, "--store", prep, "--orb", orb, "--out", str(d / "p.txt"),
                  "--record", str(d / "p.h5"), "--threads", "1"],
        "adapt": ["adapt", "--checkpoint", ck, "--store", prep, "--orb", orb, "--out", str(d / "a.txt"),
                  "--record", str(d / "a.h5"), "--adapted-checkpoint", str(d / "a.pt"),
                  "--options", '{"iterations": 1}', "--threads", "1"],
    }


@pytest.mark.parametrize("command", ["prepare", "orb", "infer", "adapt"])
def test_a_full_disk_is_one_line_naming_the_file_and_the_previous_output_stays(good, small_disk, capsys,
                                                                                command):
    d = small_disk.mount / "out"
    argv = _commands(good, d)[command]
    assert main(["-q", *argv]) == 0
    before = snapshot(d)
    size = sum((d / p).stat().st_size for p in before)
    # room for half the outputs: the writer starts, and the disk fills under it
    small_disk.fill(leave=size // 2)
    capsys.readouterr()
    assert main(["-q", *argv]) == 2
    line = one_error_line(capsys)
    named = line.split(": error: ", 1)[1].split(": ", 1)[0]
    assert "no space left on the device" in line and Path(named).parent == d, line
    assert snapshot(d) == before  # every previous output whole, no temporary, nothing partial
    small_disk.empty()
    assert main(["-q", *argv]) == 0
    assert snapshot(d).keys() == before.keys()  # written again once there is room (with new times inside)


def test_a_training_that_fills_the_disk_resumes_from_its_last_checkpoint(good, small_disk, capsys, caplog,
                                                                         tmp_path):
    import logging

    from orbsfm.train.checkpoint import load_checkpoint

    i = good["train"].index("--options")
    options = {**json.loads(good["train"][i + 1]), "iterations": 3}
    argv = [*good["train"][:i + 1], json.dumps(options), *good["train"][i + 2:]]
    out_at = argv.index("--out") + 1
    unbroken = tmp_path / "unbroken"
    argv[out_at] = str(unbroken)
    assert main(["-q", *argv]) == 0

    run = small_disk.mount / "run"
    argv[out_at] = str(run)
    state = (unbroken / "checkpoint_latest.pt").stat().st_size
    # room for one checkpoint and half of the next: the first is kept, the second cannot be written
    small_disk.fill(leave=state + state // 2)
    capsys.readouterr()
    assert main(["-q", *argv]) == 2
    line = one_error_line(capsys)
    latest = run / "train" / "checkpoint_latest.pt"
    assert f"{latest}: no space left on the device" in line, line
    assert load_checkpoint(latest)["iteration"] == 1
    assert sorted(p.name for p in (run / "train").iterdir()) == ["checkpoint_latest.pt", "config.yaml",
                                                                  "fingerprint.txt", "log.csv"]
    assert not list(run.glob("*.pt"))  # no final output before the run completes

    small_disk.empty()
    with caplog.at_level(logging.INFO, logger="orbsfm.train.trainer"):
        assert main(["-q", *argv]) == 0
    assert [r.getMessage() for r in caplog.records if "resumed" in r.getMessage()] == [
        f"resumed {latest} at iteration 1"]
    # and trained on to an unbroken run's weights, to the bit (training on the CPU is deterministic)
    a, b = load_checkpoint(run / "checkpoint_best.pt"), load_checkpoint(unbroken / "checkpoint_best.pt")
    assert a["iteration"] == b["iteration"] == 3
    for net in ("depth_net", "pose_net"):
        assert all(np.array_equal(a[net][k].numpy(), b[net][k].numpy()) for k in b[net])
    rows = (run / "log.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == ["1", "2", "3"]


def test_a_flipped_or_truncated_checkpoint_is_named_by_its_reader(good, tmp_path, capsys):
    """torch.load would read flipped weight bytes as other weights: the zip records' CRC-32 catch them."""
    import shutil

    from conftest import flip_keeping_stat

    ck = tmp_path / "checkpoint_best.pt"
    shutil.copy2(good["checkpoint"], ck)
    out = tmp_path / "p.txt"
    argv = ["-q", "infer", "--checkpoint", str(ck), "--store", str(good["prep"]), "--orb", str(good["orb"]),
            "--out", str(out), "--threads", "1"]
    flip_keeping_stat(ck, at=0.5)
    capsys.readouterr()
    assert main(argv) == 2
    line = one_error_line(capsys)
    assert f"{ck}: checkpoint is damaged: its record " in line and "fails its CRC-32 check" in line, line
    ck.write_bytes(good["checkpoint"].read_bytes()[:-1000])
    assert main(argv) == 2
    line = one_error_line(capsys)
    assert f"{ck}: not a readable orbsfm checkpoint" in line, line
    assert not out.exists()


def test_a_truncated_chunk_of_a_prepared_or_orb_store_is_named_by_its_reader(good, tmp_path, capsys):
    import shutil

    for store, array in ((good["prep"], "rgb"), (good["orb"], "records")):
        copy = tmp_path / store.name
        shutil.copytree(store, copy)
        prep, orb = (copy, good["orb"]) if array == "rgb" else (good["prep"], copy)
        chunk = first_chunk(copy, array)
        chunk.write_bytes(chunk.read_bytes()[: chunk.stat().st_size // 2])
        out = tmp_path / "p.txt"
        assert main(["-q", "infer", "--checkpoint", str(good["checkpoint"]), "--store", str(prep), "--orb", str(orb),
                     "--out", str(out), "--threads", "1"]) == 2
        line = one_error_line(capsys)
        # the loader reads snippets ahead, so the first to fail is any snippet that overlaps chunk 0
        per_chunk = zarr.open_array(copy / array, mode="r").chunks[0]
        found = re.search(rf"{re.escape(str(copy))}: frames (\d+)-(\d+) cannot be read: a damaged chunk", line)
        assert found, line
        first, last = int(found[1]), int(found[2])
        assert first <= last and first < per_chunk, (line, per_chunk)
        assert not out.exists()
        shutil.rmtree(copy)


def test_flipped_chunk_bytes_are_a_reader_error_or_other_values_and_the_trust_rule_misses_both(good, tmp_path):
    """The gap that `orbsfm audit` closes (tests/test_workflow.py): bytes changed in place with the
    size and time kept. A raw frame chunk has no checksum, so its reader returns other pixels; an
    lz4 chunk decodes to other records, or fails where the flip breaks its format. Either way the
    sidecar still passes its size + mtime rule, so a command that trusts it records the old digest."""
    import shutil

    from conftest import flip_keeping_stat
    from orbsfm.errors import InputError
    from orbsfm.io.store import open_prepared
    from orbsfm.orb.store import open_orb
    from orbsfm.provenance.hashing import content_hash
    from orbsfm.provenance.sidecars import DigestBook, Recording, write_sidecar

    for store, array in ((good["prep"], "rgb"), (good["orb"], "records")):
        copy = tmp_path / store.name
        shutil.copytree(store, copy)
        write_sidecar(copy, content_hash(copy), Recording("test"))
        if array == "rgb":
            def read(p):
                return open_prepared(p).frames(0, len(open_prepared(p)))
        else:
            def read(p):
                f = open_orb(p).frames(0, len(open_orb(p)))
                return np.concatenate([f.xy.view(np.uint8).ravel(), f.response.view(np.uint8).ravel(),
                                       f.descriptors.ravel()])
        before = read(copy)
        recorded = DigestBook().digest(copy)
        flip_keeping_stat(first_chunk(copy, array), at=0.5)
        try:
            after = read(copy)
        except InputError as e:
            assert str(e).startswith(f"{copy}: frames 0-") and "cannot be read" in str(e), e
        else:
            assert not np.array_equal(after, before)
        assert DigestBook().digest(copy) == recorded  # trusted by size and time: the flip goes unseen
        assert DigestBook(rehash=True).digest(copy) != recorded  # what audit does: hash the bytes
        shutil.rmtree(copy)


def test_two_commands_writing_one_store_at_once_leave_one_whole_store_and_its_own_sidecar(good, tmp_path):
    """Two `orbsfm prepare` at two sizes into one --out, started together, three times: each time
    both finish, and the store is one of the two, whole, with the sidecar of its own bytes."""
    from orbsfm.io.store import open_prepared
    from orbsfm.provenance.hashing import content_hash
    from orbsfm.provenance.sidecars import read_sidecar

    out = tmp_path / "00.zarr"
    odo = str(good["trees"]["kitti_odometry"])
    cmds = [[sys.executable, "-m", "orbsfm.cli.main", "-q", "prepare", "kitti-odometry", "--root", odo, "--sequence",
             "00", "--size", size, "--out", str(out)] for size in ("128x64", "96x48")]
    frames = len(open_prepared(good["prep"]))
    for _ in range(3):
        procs = [subprocess.Popen(c, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for c in cmds]
        results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
        assert [r for r, _ in results] == [0, 0], results
        store = open_prepared(out)
        assert store.size in ((128, 64), (96, 48)) and len(store) == frames
        assert store.frames(0, frames).shape[1:3] == store.size[::-1]  # every chunk of that one store
        side = read_sidecar(out)
        assert side is not None and side.sha256 == content_hash(out)
        assert sorted(p.name for p in tmp_path.iterdir()) == ["00.zarr", "00.zarr" + SIDECAR_SUFFIX]


def test_a_log_row_the_disk_cannot_take_is_cut_back_and_named(small_disk):
    """The training log is appended row by row: on a full disk the row goes, the rows before stay."""
    from types import SimpleNamespace

    from orbsfm.errors import OutputError
    from orbsfm.train.trainer import Trainer

    out = small_disk.mount / "train"
    out.mkdir()
    trainer = SimpleNamespace(out=out, CSV_FIELDS=Trainer.CSV_FIELDS, _csv_text=Trainer._csv_text)
    row = {"iteration": 7, "total": 0.5}
    small_disk.fill(leave=0)
    with pytest.raises(OutputError, match=r"log\.csv: no space left on the device to log iteration 7"):
        Trainer._append_csv(trainer, row)
    assert not (out / "log.csv").exists()  # a new log: none rather than an empty one
    small_disk.empty()
    earlier = "x" * 4095 + "\n"  # a whole page: the next byte needs one more
    (out / "log.csv").write_text(earlier)
    small_disk.fill(leave=0)
    with pytest.raises(OutputError, match="the log is kept up to the row before"):
        Trainer._append_csv(trainer, row)
    assert (out / "log.csv").read_text() == earlier
