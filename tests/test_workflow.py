"""End to end: the Snakemake DAG on a tiny synthetic world, and reruns after
edits to the orbsfm package."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from conftest import REPO
from orbsfm.io.store import open_prepared
from orbsfm.orb.params import OrbParams, orb_id

pytestmark = pytest.mark.workflow

TINY = {
    "synthetic": {
        "root": "data/synthetic", "seed": 3, "native_size": [621, 188],
        "kitti_raw": {"date": "2011_09_26", "drives": ["0001", "0002", "0005"], "frames": 5},
        "kitti_odometry": {"sequences": ["00"], "frames": 5},
        "vkitti2": {"scenes": ["01"], "conditions": ["clone", "fog"], "frames": 5},
    },
    "datasets": {
        "kitti_raw": {"root": "data/synthetic/kitti_raw", "drives": "auto", "cameras": ["02", "03"],
                      "test_scenes": "config/splits/eigen_test_scenes.txt", "static_frames": None,
                      "min_speed_mps": 0.5, "val_fraction": 0.1, "split_seed": 8964,
                      "odometry_mapping": "config/splits/odometry_to_raw.yaml"},
        "kitti_odometry": {"root": "data/synthetic/kitti_odometry", "sequences": ["00"], "camera": 2},
        "vkitti2": {"root": "data/synthetic/vkitti2", "scenes": ["01"], "conditions": ["clone", "fog"], "camera": 0},
    },
    "prepare": {"width": 128, "height": 64, "interpolation": "area"},
    # the synthetic default's ORB values for 64-row frames
    "orb": {"nfeatures": 1000, "scale_factor": 2.0, "nlevels": 3, "edge_threshold": 8, "first_level": 0,
            "wta_k": 2, "score_type": "harris", "patch_size": 15, "fast_threshold": 20, "gray": "rgb"},
}
TINY["training"] = {
    "defaults": {"depth_encoder": 18, "iterations": 2, "batch_size": 2, "num_workers": 0, "val_every": 2,
                 "val_snippets": 2, "checkpoint_every": 1},
    "runs": {"baseline": {"posenet": "baseline"}, "attention": {"posenet": "attention"}},
}
TINY["adaptation"] = {"soa": {"iterations": 1}}  # one step between two looks: the cheapest real SOA
ORB_ID = orb_id(OrbParams.from_mapping(TINY["orb"]))


def snakemake(workdir: Path, *args: str, config: str = "tiny.yaml") -> subprocess.CompletedProcess:
    # --configfile takes several values: keep it last, after the targets
    cmd = [sys.executable, "-m", "snakemake", "-s", str(workdir / "Snakefile"), "-d", str(workdir), *args,
           "--configfile", str(workdir / "config" / config)]
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    return subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=workdir)


def planned(workdir: Path, changes: dict | None = None, *targets: str) -> dict[str, int]:
    """Jobs a dry run would execute, by rule (with ``changes`` merged into the config)."""
    config = "tiny.yaml"
    if changes:
        cfg = yaml.safe_load((workdir / "config" / "tiny.yaml").read_text())
        for keys, value in changes.items():
            node = cfg
            for k in keys[:-1]:
                node = node[k]
            node[keys[-1]] = value
        (workdir / "config" / "changed.yaml").write_text(yaml.safe_dump(cfg))
        config = "changed.yaml"
    res = snakemake(workdir, *targets, "-n", "--quiet", "rules", config=config)
    assert res.returncode == 0, res.stderr
    counts = {}
    for line in res.stdout.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[1].isdigit() and parts[0] not in ("total", "job", "all"):
            counts[parts[0]] = int(parts[1])
    return counts


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    """A copy of the workflow and package (so tests may edit its sources), run once."""
    wd = tmp_path_factory.mktemp("workflow")
    for name in ("config", "workflow", "envs", "orbsfm"):
        shutil.copytree(REPO / name, wd / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO / "Snakefile", wd / "Snakefile")
    (wd / "config" / "tiny.yaml").write_text(yaml.safe_dump(TINY))
    res = snakemake(wd, "--cores", "2")
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return wd


def test_dag_builds_every_prepared_store(workdir):
    stores = sorted(p.name for p in (workdir / "prepared").glob("*/*.zarr"))
    assert stores == ["00.zarr", "2011_09_26_drive_0001_02.zarr", "2011_09_26_drive_0001_03.zarr",
                      "2011_09_26_drive_0005_02.zarr", "2011_09_26_drive_0005_03.zarr",
                      "Scene01_clone.zarr", "Scene01_fog.zarr"]
    p = open_prepared(workdir / "prepared" / "vkitti2" / "Scene01_fog.zarr")
    assert p.rgb.shape == (5, 64, 128, 3) and p.attrs["original_size"] == [621, 188]
    # the Eigen test drive 0002 is never rendered, let alone prepared
    assert not (workdir / "data" / "synthetic" / "kitti_raw" / "2011_09_26" / "2011_09_26_drive_0002_sync").exists()
    for log in ("synth/kitti_raw/2011_09_26_drive_0001.log", "prepare/kitti_raw/manifest.log",
                "prepare/vkitti2/Scene01_fog.log"):
        assert (workdir / "logs" / log).is_file(), log


def test_dag_builds_an_orb_store_for_every_prepared_store(workdir):
    from orbsfm.orb.store import open_orb

    prepared = sorted(p.relative_to(workdir / "prepared") for p in (workdir / "prepared").glob("*/*.zarr"))
    orb = sorted(p.relative_to(workdir / "orb" / ORB_ID) for p in (workdir / "orb" / ORB_ID).glob("*/*.zarr"))
    assert orb == prepared and len(orb) == 7
    o = open_orb(workdir / "orb" / ORB_ID / "kitti_odometry" / "00.zarr")
    assert len(o) == 5 and o.count.min() > 50 and o.attrs["orb_id"] == ORB_ID


def test_a_training_side_change_schedules_no_orb_job(workdir):
    """The split seed feeds the training manifest and what follows it: ORB and preparation stay."""
    jobs = planned(workdir, {("datasets", "kitti_raw", "split_seed"): 1})
    assert jobs == {"kitti_raw_manifest": 1, "train": 2, "infer": 6, "adapt": 6, "evaluate": 12}


def test_an_orb_change_makes_a_new_cache_beside_the_old(workdir):
    jobs = planned(workdir, {("orb", "nfeatures"): 500})
    # the baseline PoseNet reads no ORB: only the attention run trains and predicts again
    assert jobs == {"orb": 7, "train": 1, "infer": 3, "adapt": 3, "evaluate": 6}
    res = snakemake(workdir, "-n", config="changed.yaml")
    assert "orb/" + ORB_ID not in res.stdout and res.stdout.count("orb/") >= 7


def test_manifest_splits_by_drive(workdir):
    m = json.loads((workdir / "prepared" / "kitti_raw" / "manifest.json").read_text())
    assert m["excluded_test_drives"] == ["2011_09_26_drive_0002"]
    assert len(m["train_drives"]) == 1 and len(m["val_drives"]) == 1
    assert sorted(m["train_drives"] + m["val_drives"]) == ["2011_09_26_drive_0001", "2011_09_26_drive_0005"]
    assert m["val"] == [f"{m['val_drives'][0]}_02", f"{m['val_drives'][0]}_03"]
    assert m["frames"]["train"] + m["frames"]["val"] == sum(s["frames"] for s in m["stores"].values())
    assert m["odometry_in_this_training_set"] == {}


def test_nothing_to_do_after_a_complete_run(workdir):
    assert planned(workdir) == {}


def _edit(workdir: Path, module: str):
    """Append a comment to a module of the copied package; return an undo."""
    path = workdir / module
    text = path.read_text()
    path.write_text(text + "\n# edited by test_workflow\n")
    return lambda: path.write_text(text)


def test_editing_a_prepare_module_reruns_preparation_only(workdir):
    undo = _edit(workdir, "orbsfm/prepare/stage.py")
    jobs = planned(workdir)
    undo()
    assert jobs.get("prepare_kitti_raw") == 4 and jobs.get("prepare_vkitti2") == 2
    assert jobs.get("prepare_kitti_odometry") == 1 and jobs.get("kitti_raw_manifest") == 1
    assert jobs.get("orb") == 7 and jobs.get("train") == 2  # downstream of every prepared store
    assert not any(rule.startswith("synth") for rule in jobs)
    assert planned(workdir) == {}  # undone: the checksum matches again


def test_editing_a_shared_module_reruns_every_stage_that_imports_it(workdir):
    undo = _edit(workdir, "orbsfm/io/store.py")  # synth (atomic folders) and prepare use it
    jobs = planned(workdir)
    undo()
    assert jobs.get("synth_kitti_raw_drive") == 2 and jobs.get("synth_vkitti2") == 1
    assert jobs.get("prepare_kitti_raw") == 4


def test_editing_the_orb_stage_reruns_orb_and_the_orb_runs(workdir):
    undo = _edit(workdir, "orbsfm/orb/extract.py")
    jobs = planned(workdir)
    undo()
    assert jobs == {"orb": 7, "train": 1, "infer": 3, "adapt": 3, "evaluate": 6}


def test_editing_the_renderer_reruns_synth_and_what_follows(workdir):
    undo = _edit(workdir, "orbsfm/synth/render.py")
    jobs = planned(workdir)
    undo()
    assert jobs.get("synth_kitti_odometry") == 1 and jobs.get("prepare_kitti_odometry") == 1
    assert jobs.get("synth_kitti_raw_calib") == 1


def test_lint_is_clean():
    res = subprocess.run([sys.executable, "-m", "snakemake", "--lint"], cwd=REPO, capture_output=True, text=True)
    assert res.returncode == 0
    assert "Lints for" not in res.stdout + res.stderr


def test_training_rule_writes_protected_checkpoints(workdir):
    from orbsfm.train.checkpoint import load_checkpoint

    target = "models/baseline/checkpoint_best.pt"
    res = snakemake(workdir, "--cores", "2", target)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    out = workdir / "models" / "baseline"
    state = load_checkpoint(out / "checkpoint_latest.pt")
    assert state["iteration"] == 2 and state["options"]["posenet"] == "baseline"
    for name in ("checkpoint_best.pt", "checkpoint_latest.pt", "log.csv", "config.yaml"):
        assert not (out / name).stat().st_mode & 0o222, name  # protected: read-only
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["options"]["iterations"] == 2 and len(cfg["train_stores"]) == 2
    assert planned(workdir, None, target) == {}
    # a training-only change schedules training and nothing upstream of it
    assert planned(workdir, {("training", "defaults", "lr"): 2e-4}, target) == {"train": 1}


def test_every_run_predicts_and_evaluates_every_test_sequence(workdir):
    from orbsfm.adapt.soa import SoaOptions
    from orbsfm.io.poses import read_pose_file

    soa = SoaOptions(iterations=1).adapt_id
    seqs = ["kitti_odometry/00", "vkitti2/Scene01_clone", "vkitti2/Scene01_fog"]
    for run in ("baseline", "attention"):
        for adapt in ("none", soa):
            for seq in seqs:
                pred = read_pose_file(workdir / "predictions" / run / adapt / f"{seq}.txt")
                assert pred.poses.shape == (5, 4, 4)
                m = json.loads((workdir / "metrics" / run / adapt / f"{seq}.json").read_text())
                assert m["frames"] == 5 and m["align"] == "7dof" and m["ate_m"] >= 0
                assert m["t_err_pct"] is None and "no segment" in m["segment_note"]  # 5 frames: no 100 m
        assert (workdir / "predictions" / run / soa / "vkitti2" / "Scene01_fog.pt").is_file()
    # the odometry ground truth is the download's own poses file
    log = (workdir / "logs" / "evaluate" / "baseline" / "none" / "kitti_odometry" / "00.log").read_text()
    assert "kitti_odometry/poses/00.txt" in log
