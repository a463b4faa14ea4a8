"""The paper-scale DAG (config/kitti.yaml) on a fake KITTI tree of empty files, and how to plan it.

Shared by tests/test_scaling.py (job counts) and benchmarks/bench_planning.py
(how long planning takes): the same tree, config and command in both.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parent.parent
N_TRAIN_DRIVES = 78  # the paper: 68 training + 10 validation scenes (the 28 Eigen test drives come on top)
TABLES = ("results/table1.csv", "results/table2.csv", "results/table3.csv")


def fake_tree(root: Path) -> dict[str, str]:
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


def make_workdir(workdir: Path) -> Path:
    """A fake tree under ``workdir/data``, the config/ folder and config/kitti.yaml pointed at the tree.

    Returns the config file to pass to ``--configfile``.
    """
    roots = fake_tree(workdir / "data")
    cfg = yaml.safe_load((REPO / "config" / "kitti.yaml").read_text())
    for name, root in roots.items():
        cfg["datasets"][name]["root"] = root
    shutil.copytree(REPO / "config", workdir / "config")  # split lists and paper values, read from the workdir
    configfile = workdir / "kitti_fake.yaml"
    configfile.write_text(yaml.safe_dump(cfg))
    return configfile


def plan_command(workdir: Path, configfile: Path) -> list[str]:
    """``snakemake -n`` of Tables I-III in ``workdir``, printing the job count of each rule."""
    return [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(workdir), "-n",
            "--quiet", "rules", "--configfile", str(configfile), "--", *TABLES]


def plan_env() -> dict[str, str]:
    """The environment with this interpreter's bin/ first on PATH (the rules' ``orbsfm`` command)."""
    return {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}


def job_counts(stdout: str) -> dict[str, int]:
    """{rule: jobs} from the ``--quiet rules`` summary (``total`` included)."""
    return {p[0]: int(p[1]) for p in (l.split() for l in stdout.splitlines())
            if len(p) == 2 and p[1].isdigit() and p[0] != "job"}


def timed_plan(workdir: Path, configfile: Path):
    """Run :func:`plan_command` once: (completed process, wall s, the planner's CPU s).

    CPU is the child's user + sys time, so other work on the cores does not count.
    """
    import resource
    import subprocess
    import time

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = subprocess.run(plan_command(workdir, configfile), capture_output=True, text=True, env=plan_env(),
                         cwd=workdir)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return res, wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
