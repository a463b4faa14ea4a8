"""Every ``orbsfm`` subcommand, given a bad input, exits 2 with one line naming the file or option."""

from __future__ import annotations

import json

import pytest

from orbsfm.cli.main import main

MISSING = "no/such/file"


def _cases(tmp):
    bad_json = tmp / "bad.json"
    bad_json.write_text("{not json")
    empty_store = tmp / "empty.zarr"
    empty_store.mkdir()
    poses = tmp / "gt.txt"
    poses.write_text("1 0 0 0 0 1 0 0 0 0 1 0\n" * 3)
    return {
        "synth kitti-raw-calib": (["synth", "kitti-raw-calib", "--out", str(poses / "x")], str(poses)),
        "synth kitti-raw-drive": (["synth", "kitti-raw-drive", "--out", str(tmp / "d"), "--seed", "0", "--frames", "0"],
                                  "--frames"),
        "synth kitti-odometry": (["synth", "kitti-odometry", "--root", str(tmp), "--sequence", "00", "--seed", "0",
                                  "--frames", "-1"], "--frames"),
        "synth vkitti2": (["synth", "vkitti2", "--out", str(tmp / "Scene01"), "--conditions", "dusk", "--seed", "0",
                           "--frames", "3"], "sunset"),
        "synth all": (["synth", "all", "--config", MISSING], MISSING),
        "prepare kitti-raw": (["prepare", "kitti-raw", "--root", MISSING, "--drive", "2011_09_26_drive_0001",
                               "--camera", "02", "--min-speed", "1", "--size", "128x64", "--out", str(tmp / "p.zarr")],
                              MISSING),
        "prepare kitti-odometry": (["prepare", "kitti-odometry", "--root", MISSING, "--sequence", "00", "--size",
                                    "128x64", "--out", str(tmp / "o.zarr")], MISSING),
        "prepare vkitti2": (["prepare", "vkitti2", "--root", MISSING, "--scene", "01", "--condition", "clone",
                             "--size", "128x64", "--out", str(tmp / "v.zarr")], MISSING),
        "manifest": (["manifest", "--stores", MISSING, "--drives", "2011_09_26_drive_0001", "--cameras", "02",
                      "--test-scenes", MISSING, "--val-fraction", "0.1", "--seed", "0", "--mapping", MISSING,
                      "--out", str(tmp / "m.json")], MISSING),
        "orb": (["orb", "--store", str(empty_store), "--out", str(tmp / "orb.zarr")], str(empty_store)),
        "train": (["train", "--manifest", MISSING, "--prepared-dir", str(tmp), "--orb-dir", str(tmp),
                   "--options", "{}", "--out", str(tmp / "run")], MISSING),
        "train options": (["train", "--manifest", MISSING, "--prepared-dir", str(tmp), "--orb-dir", str(tmp),
                           "--options", json.dumps({"lr": -1}), "--out", str(tmp / "run")], "lr"),
        "infer": (["infer", "--checkpoint", MISSING, "--store", str(empty_store), "--out", str(tmp / "p.txt")],
                  MISSING),
        "adapt": (["adapt", "--checkpoint", MISSING, "--store", str(empty_store), "--out", str(tmp / "p.txt"),
                   "--options", "{}"], MISSING),
        "adapt options": (["adapt", "--checkpoint", MISSING, "--store", str(empty_store), "--out", str(tmp / "p.txt"),
                           "--options", json.dumps({"iterations": -1})], "iterations"),
        "evaluate": (["evaluate", "--gt", MISSING, "--pred", str(poses)], MISSING),
        "evaluate lengths": (["evaluate", "--gt", str(poses), "--pred", str(poses), "--lengths", "-5"], "--lengths"),
        "info": (["info", str(empty_store)], str(empty_store)),
        "export-poses": (["export-poses", "--store", MISSING, "--out", str(tmp / "e.txt")], MISSING),
        "constant-velocity": (["constant-velocity", "--store", MISSING, "--out", str(tmp / "c.txt")], MISSING),
        "check-config": (["check-config", MISSING], MISSING),
        "table": (["table", "--config", "{not json", "--table", "table1", "--out", str(tmp / "t.csv")], "--config"),
        "audit": (["audit", str(tmp / "t.csv")], "t.csv"),
        "import-checkpoint": (["import-checkpoint", "--pose", MISSING, "--disp", MISSING, "--out", str(tmp / "r")],
                              MISSING),
        "plot-trajectories": (["plot-trajectories", "--gt", MISSING, "--pred", f"a={poses}", "--out",
                               str(tmp / "f.png")], MISSING),
        "plot-attention": (["plot-attention", "--checkpoint", MISSING, "--store", str(empty_store), "--orb", MISSING,
                            "--frames", "0", "--intervals", "1", "--out", str(tmp / "a.png")], MISSING),
    }


CASES = sorted([
    "synth kitti-raw-calib", "synth kitti-raw-drive", "synth kitti-odometry", "synth vkitti2", "synth all",
    "prepare kitti-raw", "prepare kitti-odometry", "prepare vkitti2", "manifest", "orb", "train", "train options",
    "infer", "adapt", "adapt options", "evaluate", "evaluate lengths", "info", "export-poses", "constant-velocity",
    "check-config", "table", "audit", "import-checkpoint", "plot-trajectories", "plot-attention"])


@pytest.mark.parametrize("case", CASES)
def test_a_bad_input_is_one_line_naming_it(case, tmp_path, capsys):
    argv, named = _cases(tmp_path)[case]
    code = main(["--quiet", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    err = [line for line in err if not line.startswith(("INFO ", "WARNING "))]
    assert code == 2, err
    assert len(err) == 1, err
    assert err[0].startswith(f"orbsfm {argv[0]}") and "error:" in err[0], err
    assert named in err[0], err
    assert "Traceback" not in err[0]


def test_every_subcommand_has_a_bad_input_case():
    from orbsfm.cli.main import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    commands = set(sub.choices)
    covered = {case.split()[0] for case in CASES}
    assert commands == covered
    synth = next(a for a in sub.choices["synth"]._actions if a.dest == "layout")
    assert {f"synth {c}" for c in synth.choices} <= set(CASES)
