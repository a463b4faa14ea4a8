"""The paper-scale DAG (config/kitti.yaml) planned on a fake KITTI tree of empty files."""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import yaml

from conftest import REPO

N_TRAIN_DRIVES = 78  # the paper: 68 training + 10 validation scenes (the 28 Eigen test drives come on top)


def _fake_tree(root: Path) -> dict[str, str]:
    """KITTI-raw, odometry and vKITTI2 folders with the real names, every file empty."""
    test = [l.strip() for l in (REPO / "config" / "splits" / "eigen_test_scenes.txt").read_text().splitlines()
            if l.strip() and not l.startswith("#")]
    train = [f"2011_09_30_drive_{1000 + i:04d}" for i in range(N_TRAIN_DRIVES)]
    raw = root / "kitti_raw"
    for drive in test + train:
        date = drive[:10]
        for sub in ("image_02/data", "image_03/data", "oxts/data"):
            (raw / date / f"{drive}_sync" / sub).mkdir(parents=True, exist_ok=True)
        for name in ("calib_cam_to_cam.txt", "calib_imu_to_velo.txt", "calib_velo_to_cam.txt"):
            (raw / date / name).touch()
    odo = root / "kitti_odometry"
    (odo / "poses").mkdir(parents=True)
    for s in range(11):
        (odo / "sequences" / f"{s:02d}" / "image_2").mkdir(parents=True)
        (odo / "poses" / f"{s:02d}.txt").touch()
    vk = root / "vkitti2"
    for scene in ("01", "20"):
        for cond in ("clone", "fog", "morning"):
            (vk / f"Scene{scene}" / cond / "frames" / "rgb" / "Camera_0").mkdir(parents=True)
    return {"kitti_raw": str(raw), "kitti_odometry": str(odo), "vkitti2": str(vk)}


def test_the_paper_scale_dag_plans_every_job_in_under_5_seconds(tmp_path):
    roots = _fake_tree(tmp_path / "data")
    cfg = yaml.safe_load((REPO / "config" / "kitti.yaml").read_text())
    for name, root in roots.items():
        cfg["datasets"][name]["root"] = root
    shutil.copytree(REPO / "config", tmp_path / "config")  # split lists and paper values, read from the workdir
    (tmp_path / "kitti_fake.yaml").write_text(yaml.safe_dump(cfg))
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(tmp_path), "-n",
           "--quiet", "rules", "--configfile", str(tmp_path / "kitti_fake.yaml"), "--",
           "results/table1.csv", "results/table2.csv", "results/table3.csv"]
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    # the planner's own CPU time (user + sys of the child): what it takes on an idle machine,
    # whatever else the test run has on the same cores
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp_path)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    seconds = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    assert res.returncode == 0, res.stderr[-3000:]
    jobs = {p[0]: int(p[1]) for p in (l.split() for l in res.stdout.splitlines())
            if len(p) == 2 and p[1].isdigit() and p[0] not in ("job", "total")}
    seqs, vk = 11, 6
    assert jobs["prepare_kitti_raw"] == 2 * N_TRAIN_DRIVES and jobs["prepare_kitti_odometry"] == seqs
    assert jobs["prepare_vkitti2"] == vk and jobs["orb"] == 2 * N_TRAIN_DRIVES + seqs + vk
    assert jobs["train"] == 3 and jobs["kitti_raw_manifest"] == 1
    # table1: 3 runs x 11 sequences without and with SOA; table3: baseline and attention without, attention with
    assert jobs["infer"] == 3 * seqs + 2 * vk
    # table2: 3 variants beyond the default on 07 and 09
    assert jobs["adapt"] == 3 * seqs + 3 * 2 + vk
    assert jobs["constant_velocity"] == seqs + vk and jobs["groundtruth"] == vk
    assert jobs["evaluate"] == 6 * seqs + seqs + 3 * 2 + 3 * vk + vk
    assert jobs["table"] == 3
    assert not any(rule.startswith("synth") for rule in jobs)
    assert seconds < 5.0, f"planning took {seconds:.1f} s of CPU ({wall:.1f} s wall)"
