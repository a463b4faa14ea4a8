"""Every ``orbsfm`` subcommand, given a bad input, exits 2 with one line naming the file or option."""

from __future__ import annotations

import json

import pytest

from conftest import REPO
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


# --- malformed files: every file that every subcommand reads -----------------------------------
#
# Each case damages one file of an otherwise good set of inputs (the tiny world's trees, a
# prepared and an ORB store of odometry 00, a one-step training run, its pose files), runs the
# command in-process, and restores the file. The damage is what a user meets: a download cut
# short (a text file or an image truncated to half its bytes), an editor's slip in JSON or
# YAML, a store whose metadata is not JSON, a checkpoint or HDF5 file of other bytes.
# `orbsfm table` and `orbsfm audit` read a built DAG's files: tests/test_workflow.py,
# test_the_table_and_audit_commands_name_a_malformed_input (READS names them too).

READS = {  # what each subcommand reads: a case below for each (table, audit: test_workflow.py)
    "synth": ["config YAML"],
    "prepare": ["kitti-raw calib_cam_to_cam.txt", "kitti-raw calib_velo_to_cam.txt", "kitti-raw calib_imu_to_velo.txt",
                "kitti-raw timestamps.txt", "kitti-raw OXTS packet", "kitti-raw image", "kitti-raw static-frame list",
                "kitti-odometry calib.txt", "kitti-odometry times.txt", "kitti-odometry poses", "kitti-odometry image",
                "vkitti2 intrinsic.txt", "vkitti2 extrinsic.txt", "vkitti2 image"],
    "manifest": ["store", "test scenes", "mapping YAML"],
    "orb": ["store"],
    "train": ["manifest JSON", "manifest without its keys", "prepared store", "ORB store", "work state checkpoint",
              "work state log.csv"],
    "infer": ["checkpoint", "store", "ORB store"],
    "adapt": ["checkpoint", "store", "ORB store"],
    "evaluate": ["gt poses", "predicted poses", "store"],
    "info": ["store"],
    "export-poses": ["store"],
    "constant-velocity": ["store"],
    "check-config": ["config YAML"],
    "table": ["metric JSON", "HDF5 record", "training config YAML", "store metadata", "paper YAML"],
    "audit": ["provenance JSON"],
    "import-checkpoint": ["released pose weights", "released depth weights"],
    "plot-trajectories": ["gt poses", "predicted poses"],
    "plot-attention": ["checkpoint", "store", "ORB store"],
}
IN_WORKFLOW_TEST = ("table", "audit")


def truncate(path):
    """Half the bytes: a copy or download cut short."""
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def garbage(path):
    path.write_bytes(b"\x00\x93NUMPY-like garbage, not what the reader expects\xff" * 8)


def bad_json(path):
    path.write_text('{"train": ["00"], val: []}')  # the example: a key without quotes


def bad_yaml(path):
    path.write_text("training:\n  defaults: {lr: 1e-3\n  seeds: [0]\n")


def keyless_json(path):
    path.write_text('{"stores": []}')


def bad_zarr(store):
    (store / "zarr.json").write_text('{"zarr_format": 3, "node_type": "group", "attributes": {')


def bad_csv(path):
    lines = path.read_text().splitlines()
    path.write_text("\n".join([*lines[:-1], lines[-1].rsplit(",", 3)[0]]) + "\n")  # the last row cut short


def _malformed_cases(g):
    """{case: (argv, the file damaged, how, the path the message names)}."""
    raw = g["trees"]["kitti_raw"]
    date, drive = raw / "2011_09_26", raw / "2011_09_26" / "2011_09_26_drive_0001_sync"
    odo, vk = g["trees"]["kitti_odometry"], g["trees"]["vkitti2"] / "Scene01" / "clone"
    out = g["root"] / "out"
    prep_raw = ["prepare", "kitti-raw", "--root", str(raw), "--drive", "2011_09_26_drive_0001", "--camera", "02",
                "--size", "128x64", "--out", str(out / "r.zarr")]
    prep_odo = ["prepare", "kitti-odometry", "--root", str(odo), "--sequence", "00", "--size", "128x64",
                "--out", str(out / "o.zarr")]
    prep_vk = ["prepare", "vkitti2", "--root", str(g["trees"]["vkitti2"]), "--scene", "01", "--condition", "clone",
               "--size", "128x64", "--out", str(out / "v.zarr")]
    speed = ["--min-speed", "0"]
    ck, prep, orb, gt, pred = g["checkpoint"], g["prep"], g["orb"], g["gt"], g["pred"]
    infer = ["infer", "--checkpoint", str(ck), "--store", str(prep), "--orb", str(orb), "--out", str(out / "p.txt")]
    adapt = ["adapt", "--checkpoint", str(ck), "--store", str(prep), "--orb", str(orb), "--out", str(out / "a.txt"),
             "--options", '{"iterations": 1}']
    attention = ["plot-attention", "--checkpoint", str(ck), "--store", str(prep), "--orb", str(orb), "--frames", "0",
                 "--intervals", "1", "--out", str(out / "att.png")]
    evaluate = ["evaluate", "--gt", str(gt), "--pred", str(pred), "--store", str(prep), "--lengths", "1"]
    trajectories = ["plot-trajectories", "--gt", str(gt), "--pred", f"cv={pred}", "--out", str(out / "t.png")]
    manifest = ["manifest", "--stores", str(prep), "--drives", "2011_09_26_drive_0001", "--cameras", "02",
                "--test-scenes", str(REPO / "config" / "splits" / "eigen_test_scenes.txt"), "--val-fraction", "0",
                "--seed", "0", "--mapping", str(REPO / "config" / "splits" / "odometry_to_raw.yaml"),
                "--out", str(out / "m.json")]
    scenes, mapping = g["root"] / "scenes.txt", g["root"] / "mapping.yaml"
    scenes.write_text((REPO / "config" / "splits" / "eigen_test_scenes.txt").read_text())
    mapping.write_text((REPO / "config" / "splits" / "odometry_to_raw.yaml").read_text())
    manifest_own = [*manifest[:8], str(scenes), *manifest[9:14], str(mapping), *manifest[15:]]
    pose_w, disp_w = g["root"] / "exp_pose.pth.tar", g["root"] / "dispnet.pth.tar"
    for p in (pose_w, disp_w):
        p.write_bytes(b"")
    released = ["import-checkpoint", "--pose", str(pose_w), "--disp", str(disp_w), "--out", str(out / "released")]
    work = g["root"] / "run" / "train"
    first_png = lambda d: sorted(d.glob("*.png"))[0]  # noqa: E731
    return {
        "synth: config YAML": (["synth", "all", "--config", str(g["config"])], g["config"], bad_yaml, g["config"]),
        "prepare: kitti-raw calib_cam_to_cam.txt": ([*prep_raw, *speed], date / "calib_cam_to_cam.txt", truncate, None),
        "prepare: kitti-raw calib_velo_to_cam.txt": ([*prep_raw, *speed], date / "calib_velo_to_cam.txt", truncate,
                                                     None),
        "prepare: kitti-raw calib_imu_to_velo.txt": ([*prep_raw, *speed], date / "calib_imu_to_velo.txt", garbage,
                                                     None),
        "prepare: kitti-raw timestamps.txt": ([*prep_raw, *speed], drive / "image_02" / "timestamps.txt", truncate,
                                              None),
        "prepare: kitti-raw OXTS packet": ([*prep_raw, *speed], sorted((drive / "oxts" / "data").glob("*.txt"))[1],
                                           truncate, None),
        "prepare: kitti-raw image": ([*prep_raw, *speed], first_png(drive / "image_02" / "data"), truncate, None),
        "prepare: kitti-raw static-frame list": ([*prep_raw, "--static-frames", str(g["static"])], g["static"],
                                                 garbage, None),
        "prepare: kitti-odometry calib.txt": (prep_odo, odo / "sequences" / "00" / "calib.txt", truncate, None),
        "prepare: kitti-odometry times.txt": (prep_odo, odo / "sequences" / "00" / "times.txt", truncate, None),
        "prepare: kitti-odometry poses": (prep_odo, odo / "poses" / "00.txt", truncate, None),
        "prepare: kitti-odometry image": (prep_odo, first_png(odo / "sequences" / "00" / "image_2"), truncate, None),
        "prepare: vkitti2 intrinsic.txt": (prep_vk, vk / "intrinsic.txt", truncate, None),
        "prepare: vkitti2 extrinsic.txt": (prep_vk, vk / "extrinsic.txt", truncate, None),
        "prepare: vkitti2 image": (prep_vk, sorted((vk / "frames" / "rgb" / "Camera_0").glob("*.jpg"))[0], truncate,
                                   None),
        "manifest: store": (manifest, prep, bad_zarr, None),
        "manifest: test scenes": (manifest_own, scenes, garbage, None),
        "manifest: mapping YAML": (manifest_own, mapping, bad_yaml, None),
        "orb: store": (["orb", "--store", str(prep), "--out", str(out / "orb.zarr"), "--nlevels", "3"], prep, bad_zarr,
                       None),
        "train: manifest JSON": (g["train"], g["manifest"], bad_json, None),
        "train: manifest without its keys": (g["train"], g["manifest"], keyless_json, None),
        "train: prepared store": (g["train"], prep, bad_zarr, None),
        "train: ORB store": (g["train"], orb, bad_zarr, None),
        "train: work state checkpoint": (g["train"], work / "checkpoint_latest.pt", truncate, None),
        "train: work state log.csv": (g["train"], work / "log.csv", bad_csv, None),
        "infer: checkpoint": (infer, ck, truncate, None),
        "infer: store": (infer, prep, bad_zarr, None),
        "infer: ORB store": (infer, orb, bad_zarr, None),
        "adapt: checkpoint": (adapt, ck, garbage, None),
        "adapt: store": (adapt, prep, bad_zarr, None),
        "adapt: ORB store": (adapt, orb, bad_zarr, None),
        "evaluate: gt poses": (evaluate, gt, truncate, None),
        "evaluate: predicted poses": (evaluate, pred, garbage, None),
        "evaluate: store": (evaluate, prep, bad_zarr, None),
        "info: store": (["info", str(prep)], prep, bad_zarr, None),
        "export-poses: store": (["export-poses", "--store", str(prep), "--out", str(out / "e.txt")], prep, bad_zarr,
                                None),
        "constant-velocity: store": (["constant-velocity", "--store", str(prep), "--out", str(out / "c.txt")], prep,
                                     bad_zarr, None),
        "check-config: config YAML": (["check-config", str(g["config"])], g["config"], bad_yaml, None),
        "import-checkpoint: released pose weights": (released, pose_w, garbage, None),
        "import-checkpoint: released depth weights": (released, disp_w, garbage, None),
        "plot-trajectories: gt poses": (trajectories, gt, truncate, None),
        "plot-trajectories: predicted poses": (trajectories, pred, bad_json, None),
        "plot-attention: checkpoint": (attention, ck, truncate, None),
        "plot-attention: store": (attention, prep, bad_zarr, None),
        "plot-attention: ORB store": (attention, orb, bad_zarr, None),
    }


MALFORMED = sorted(f"{command}: {kind}" for command, kinds in READS.items() if command not in IN_WORKFLOW_TEST
                   for kind in kinds)


def _snapshot(path):
    """What restores ``path`` after the damage: its bytes, or a store's metadata."""
    target = path / "zarr.json" if path.is_dir() else path
    data = target.read_bytes()
    return lambda: target.write_bytes(data)


@pytest.mark.parametrize("case", MALFORMED)
def test_a_malformed_file_is_one_line_naming_it(case, good, capsys, monkeypatch):
    argv, path, damage, named = _malformed_cases(good)[case]
    if case == "import-checkpoint: released depth weights":  # the pose weights, read first, good
        import torch
        from test_released import _released_attention_pose

        torch.save({"epoch": 1, "state_dict": _released_attention_pose()}, good["root"] / "exp_pose.pth.tar")
    restore = _snapshot(path)
    damage(path)
    try:
        code = main(["--quiet", *argv])
    finally:
        restore()
    err = [line for line in capsys.readouterr().err.strip().splitlines() if not line.startswith(("INFO ", "WARNING "))]
    assert code == 2, err
    assert len(err) == 1 and "Traceback" not in err[0], err
    assert err[0].startswith(f"orbsfm {argv[0]}") and "error:" in err[0], err
    assert str(named or path) in err[0], err


def test_every_file_a_subcommand_reads_has_a_malformed_case(good):
    from orbsfm.cli.main import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert set(sub.choices) == set(READS)  # a new subcommand must say what it reads
    assert set(_malformed_cases(good)) == set(MALFORMED)
