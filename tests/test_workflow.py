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
from tiny_dag import TINY_CONFIG, copy_workflow, held_log, snakemake, snakemake_command

pytestmark = pytest.mark.workflow

TINY = yaml.safe_load((REPO / TINY_CONFIG).read_text())
ORB_ID = orb_id(OrbParams.from_mapping(TINY["orb"]))
# what an ORB change reruns: every cache, and the attention run (3 predictions, 3 + 1 adaptations, tables, figures)
ORB_RUN_JOBS = {"orb": 7, "train": 1, "infer": 3, "adapt": 4, "evaluate": 7, "table": 3, "plot_trajectories": 3,
                "plot_attention": 1}


def planned(workdir: Path, changes: dict | None = None, *targets: str) -> dict[str, int]:
    """Jobs a dry run would execute, by rule (with ``changes`` merged into the config)."""
    config = TINY_CONFIG
    if changes:
        cfg = yaml.safe_load((workdir / TINY_CONFIG).read_text())
        for keys, value in changes.items():
            node = cfg
            for k in keys[:-1]:
                node = node[k]
            node[keys[-1]] = value
        (workdir / "config" / "changed.yaml").write_text(yaml.safe_dump(cfg))
        config = "config/changed.yaml"
    res = snakemake(workdir, *targets, "-n", "--quiet", "rules", config=config)
    assert res.returncode == 0, res.stderr
    counts = {}
    for line in res.stdout.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[1].isdigit() and parts[0] not in ("total", "job", "all"):
            counts[parts[0]] = int(parts[1])
    return counts


@pytest.fixture(scope="module")
def workdir(tiny_dag) -> Path:
    """The session's run of the test world (tests/tiny_dag.py): a copy of the workflow and package,
    run once, the rendered downloads read-only while the rest ran. This module's tests edit it."""
    return tiny_dag["workdir"]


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
    assert jobs == {"kitti_raw_manifest": 1, "train": 2, "infer": 6, "adapt": 5, "evaluate": 11, "table": 3,
                    "plot_trajectories": 3, "plot_attention": 1}


def test_an_orb_change_makes_a_new_cache_beside_the_old(workdir):
    jobs = planned(workdir, {("orb", "nfeatures"): 500})
    # the baseline PoseNet reads no ORB: only the attention run trains and predicts again
    assert jobs == ORB_RUN_JOBS
    res = snakemake(workdir, "-n", config="config/changed.yaml")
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
    undo = _edit(workdir, "orbsfm/io/atomic.py")  # synth and prepare write their folders with it
    jobs = planned(workdir)
    undo()
    assert jobs.get("synth_kitti_raw_drive") == 2 and jobs.get("synth_vkitti2") == 1
    assert jobs.get("prepare_kitti_raw") == 4


def test_editing_the_orb_stage_reruns_orb_and_the_orb_runs(workdir):
    undo = _edit(workdir, "orbsfm/orb/extract.py")
    jobs = planned(workdir)
    undo()
    assert jobs == ORB_RUN_JOBS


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


def test_the_training_log_holds_every_step_and_every_validation_once(workdir):
    """2 steps, validation every 2: the loop's validation after step 2 is the last (the command
    validated the final weights a second time, a repeated row and a second best checkpoint)."""
    import csv

    with open(workdir / "models" / "attention" / "log.csv") as f:
        rows = [(r["iteration"], bool(r["total"]), bool(r["val_total"])) for r in csv.DictReader(f)]
    assert TINY["training"]["defaults"]["iterations"] == 2 and TINY["training"]["defaults"]["val_every"] == 2
    assert rows == [("1", True, False), ("2", True, False), ("2", False, True)], rows


def test_every_table_cell_is_predicted_and_evaluated(workdir):
    from orbsfm.adapt.soa import SoaOptions
    from orbsfm.io.poses import read_pose_file

    soa = SoaOptions(iterations=1).adapt_id
    cells = [(run, adapt, seq) for run in ("baseline", "attention") for adapt in ("none", soa)
             for seq in ["kitti_odometry/00"]]
    cells += [(run, adapt, f"vkitti2/Scene01_{c}") for run, adapt in (("baseline", "none"), ("attention", "none"),
                                                                       ("attention", soa)) for c in ("clone", "fog")]
    cells += [(run, "none", seq) for run in ["constant_velocity"]
              for seq in ("kitti_odometry/00", "vkitti2/Scene01_clone", "vkitti2/Scene01_fog")]
    for run, adapt, seq in cells:
        pred = read_pose_file(workdir / "predictions" / run / adapt / f"{seq}.txt")
        assert pred.poses.shape == (5, 4, 4)
        m = json.loads((workdir / "metrics" / run / adapt / f"{seq}.json").read_text())
        assert m["frames"] == 5 and m["align"] == "7dof" and m["ate_m"] >= 0
        assert m["t_err_pct"] is None and "no segment" in m["segment_note"]  # 5 frames: no 100 m
    assert (workdir / "predictions" / "attention" / soa / "vkitti2" / "Scene01_fog.pt").is_file()
    assert not (workdir / "predictions" / "baseline" / soa / "vkitti2").exists()  # no table asks for it
    # the odometry ground truth is the download's own poses file
    log = (workdir / "logs" / "evaluate" / "baseline" / "none" / "kitti_odometry" / "00.log").read_text()
    assert "kitti_odometry/poses/00.txt" in log


def _table(workdir: Path, name: str) -> list[dict]:
    import csv

    return list(csv.DictReader((workdir / "results" / f"{name}.csv").read_text().splitlines()))


def test_tables_hold_every_method_and_sequence_with_its_metrics(workdir):
    from orbsfm.adapt.soa import SoaOptions

    t1 = _table(workdir, "table1")
    assert [r["method"] for r in t1] == ["baseline", "baseline+soa", "attention", "attention+soa", "constant velocity"]
    soa = SoaOptions(iterations=1).adapt_id
    for r in t1:
        run, adapt = (r["run"], r["adapt_id"]) if r["run"] else ("constant_velocity", "none")
        m = json.loads((workdir / "metrics" / run / adapt / "kitti_odometry" / "00.json").read_text())
        assert float(r["ate_m"]) == m["ate_m"] and r["frames_evaluated"] == "5"
    assert t1[1]["adapt_id"] == soa and t1[0]["seed"] == "0" and t1[0]["code_version"]
    t2 = _table(workdir, "table2")
    assert [(r["iterations"], r["selective"], r["frames"]) for r in t2] == [("1", "yes", "3"), ("1", "no", "3")]
    assert t2[0]["adapt_id"] == soa and t2[1]["adapt_id"] == SoaOptions(iterations=1, selective=False).adapt_id
    t3 = _table(workdir, "table3")
    assert {(r["method"], r["scene"], r["condition"]) for r in t3} == {
        (m, "01", c) for m in ("baseline", "attention", "attention+soa", "constant velocity") for c in ("clone", "fog")}
    md = (workdir / "results" / "table3.md").read_text()
    assert "| Method | Metric | 01 C | 01 F |" in md and "Synthetic data" in md


def test_figures_are_drawn_for_every_table_sequence(workdir):
    figs = sorted(p.relative_to(workdir / "results" / "figures").as_posix()
                  for p in (workdir / "results" / "figures").rglob("*.png"))
    assert figs == ["attention/kitti_odometry/00.png", "trajectories/kitti_odometry/00.png",
                    "trajectories/vkitti2/Scene01_clone.png", "trajectories/vkitti2/Scene01_fog.png"]
    log = (workdir / "logs" / "figures" / "trajectories" / "kitti_odometry" / "00.log").read_text()
    ates = json.loads(log.strip().splitlines()[-1])["ate_m"]
    m = json.loads((workdir / "metrics" / "baseline" / "none" / "kitti_odometry" / "00.json").read_text())
    assert ates["baseline"] == pytest.approx(m["ate_m"], abs=1e-9)  # the figure shows what the table measures


def _audit(workdir: Path, table: str = "results/table1.csv") -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "orbsfm.cli.main", "audit", table], cwd=workdir,
                          capture_output=True, text=True)


def _tamper(path: Path):
    """Flip one byte of a file (even a protected one); return an undo that restores bytes, mode and time."""
    st, data = path.stat(), path.read_bytes()
    path.chmod(st.st_mode | 0o200)
    path.write_bytes(data[:-1] + bytes([data[-1] ^ 1]))

    def undo():
        path.write_bytes(data)
        path.chmod(st.st_mode)
        os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    return undo


def test_audit_passes_on_the_build_and_names_a_tampered_artifact(workdir):
    from orbsfm.adapt.soa import SoaOptions

    res = _audit(workdir)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr
    out = res.stdout
    # the chain reaches from the metrics down to the raw rendered frames, with the ORB cache id
    for kind in ("metrics:", "prediction:", "adapted_checkpoint:", "checkpoint:", "training_config:",
                 f"orb_cache: orb/{ORB_ID}/kitti_raw", "prepared_store: prepared/kitti_raw", "raw: data/synthetic"):
        assert kind in out, kind
    prov = json.loads((workdir / "results" / "table1.provenance.json").read_text())
    import re

    import orbsfm

    # the jobs run the installed (editable) package of this checkout: its commit, and whether it is dirty
    assert prov["code"]["orbsfm"] == orbsfm.__version__ and isinstance(prov["code"]["dirty"], bool)
    assert re.fullmatch(r"[0-9a-f]{40}", prov["code"]["git_commit"]), prov["code"]
    assert prov["libraries"]["torch"] == "2.14.1" and len(prov["rows"]) == 5
    # every digest came from the sidecar its producer wrote, or from the producers' input records
    # (raw frames); Snakemake touches each output after its job, so what no job has read since was
    # hashed once, by this build or a sibling table job, and matched its sidecar
    read_here = {k: a for k, a in prov["artifacts"].items() if a["digest_from"] not in ("sidecar", "input entry")}
    assert {a["digest_from"] for a in read_here.values()} <= {"confirmed"}
    # only outputs that no job reads (metrics, records, adapted weights, training configs) can be stale
    # here; which of them a sibling table job confirmed first depends on the job order, so the set of
    # kinds is bounded, not fixed; what every job reads (checkpoints, stores, caches) never is
    kinds_here = {a["kind"] for a in read_here.values()}
    assert kinds_here <= {"metrics", "record", "adapted_checkpoint", "training_config"}, sorted(read_here)
    assert {a["kind"] for a in prov["artifacts"].values() if a["digest_from"] == "sidecar"} >= {
        "prepared_store", "orb_cache", "checkpoint", "prediction", "manifest"}
    assert all(a["made_from"] for a in prov["artifacts"].values() if a["kind"] in ("metrics", "prediction", "checkpoint"))
    soa = SoaOptions(iterations=1).adapt_id
    for rel in (f"predictions/attention/{soa}/kitti_odometry/00.txt", "models/baseline/checkpoint_best.pt"):
        undo = _tamper(workdir / rel)
        try:
            res = _audit(workdir)
        finally:
            undo()
        assert res.returncode == 1
        assert f"{rel} is changed" in res.stderr, res.stderr
    assert _audit(workdir).returncode == 0
    assert planned(workdir) == {}  # restored: nothing to rebuild


def _damage(path: Path, text: str):
    """Replace a file's bytes (even a protected one's) with ``text``; return an undo that
    restores bytes, mode and time (so that Snakemake sees nothing changed)."""
    st, data = path.stat(), path.read_bytes()
    path.chmod(st.st_mode | 0o200)
    path.write_text(text)

    def undo():
        path.write_bytes(data)
        path.chmod(st.st_mode)
        os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    return undo


def _table_argv(workdir: Path) -> list[str]:
    """The arguments of the `orbsfm table` command that builds Table I (run from ``workdir``)."""
    import shlex

    res = snakemake(workdir, "results/table1.csv", "-n", "-p", "--forcerun", "table")
    assert res.returncode == 0, res.stderr[-2000:]
    line = next(l for l in (res.stdout + res.stderr).splitlines() if "orbsfm table --config" in l)
    words = shlex.split(line[line.index("orbsfm table"):])
    return words[1:words.index(">")]


def test_the_table_and_audit_commands_name_a_malformed_input(workdir, tmp_path, capsys, monkeypatch):
    """tests/test_cli_errors.py's READS for `table` and `audit`: each file they read, malformed,
    is one line naming it, exit 2, and no table written."""
    from orbsfm.cli.main import main

    argv = _table_argv(workdir)
    out = tmp_path / "table1.csv"
    argv[argv.index("--out") + 1] = str(out)
    paper = tmp_path / "paper.yaml"
    paper.write_text("table1: [1, 2\n")
    config = json.loads(argv[argv.index("--config") + 1])
    monkeypatch.chdir(workdir)
    cases = {  # READS["table"], then READS["audit"]
        "metric JSON": ("metrics/baseline/none/kitti_odometry/00.json", '{"ate_m": 0.5,'),
        "HDF5 record": ("predictions/baseline/none/kitti_odometry/00.h5", "not HDF5"),
        "training config YAML": ("models/baseline/config.yaml", "options: {posenet: baseline\n"),
        "store metadata": ("prepared/kitti_odometry/00.zarr/zarr.json", '{"attributes": '),
    }
    for kind, (rel, text) in cases.items():
        undo = _damage(workdir / rel, text)
        try:
            code = main(["-q", *argv, "--rehash"])
        finally:
            undo()
        err = [l for l in capsys.readouterr().err.splitlines() if "error:" in l]
        assert code == 2 and len(err) == 1 and rel in err[0], (kind, err)
        assert not out.exists(), kind
    config["tables"]["paper"] = str(paper)  # the paper's values, malformed
    argv[argv.index("--config") + 1] = json.dumps(config)
    assert main(["-q", *argv]) == 2
    err = [l for l in capsys.readouterr().err.splitlines() if "error:" in l]
    assert len(err) == 1 and str(paper) in err[0] and "not valid YAML" in err[0], err
    undo = _damage(workdir / "results" / "table1.provenance.json", '{"rows": [')
    try:
        code = main(["audit", "results/table1.csv"])
    finally:
        undo()
    err = [l for l in capsys.readouterr().err.splitlines() if "error:" in l]
    assert code == 2 and len(err) == 1 and "table1.provenance.json" in err[0] and "not valid JSON" in err[0], err
    assert planned(workdir) == {}  # restored: nothing to rebuild


def test_an_soa_knob_reruns_adaptation_evaluation_tables_and_figures_only(workdir):
    jobs = planned(workdir, {("adaptation", "soa", "lr"): 2e-4})
    # soa: 2 runs x odometry 00 (table1) + attention on both vKITTI2 conditions (table3)
    # + the table2 variant without selection (it inherits the base's lr)
    assert jobs == {"adapt": 5, "evaluate": 5, "table": 3, "plot_trajectories": 3}


def test_a_training_knob_of_one_run_reruns_that_run_and_what_follows(workdir):
    jobs = planned(workdir, {("training", "runs", "baseline"): {"posenet": "baseline", "lr": 2e-4}})
    assert jobs == {"train": 1, "infer": 3, "adapt": 1, "evaluate": 4, "table": 2, "plot_trajectories": 3}


def test_a_second_seed_trains_each_run_again_from_the_same_orb_cache_and_nothing_else(workdir):
    jobs = planned(workdir, {("training", "seeds"): [0, 1]})
    # baseline-seed1 and attention-seed1: no store, no ORB cache and no figure again (the figures draw
    # each method's first seed); their predictions (3 each), SOA (baseline 1, attention 4), metrics
    # and the three tables, whose cells now hold two seeds
    assert jobs == {"train": 2, "infer": 6, "adapt": 5, "evaluate": 11, "table": 3}


def test_report_holds_the_tables_and_figures_with_their_captions(workdir):
    res = snakemake(workdir, "--report", "results/report.html")
    assert res.returncode == 0, res.stderr[-2000:]
    html = (workdir / "results" / "report.html").read_text(errors="replace")
    for name in ("table1.csv", "table2.csv", "table3.csv", "Scene01_fog.png", "Trajectories", "Attention"):
        assert name in html, name
    assert "aligned to the ground truth as the metrics are" in html  # the trajectory caption


def test_jobs_submitted_through_the_cluster_generic_executor_build_the_table(workdir, tmp_path):
    """Snakemake's cluster-generic executor with a stand-in for sbatch: the jobs really run."""
    from orbsfm.adapt.soa import SoaOptions

    soa = SoaOptions(iterations=1).adapt_id
    # (an intermediate file alone would not be remade: Snakemake takes a missing input of an
    # up-to-date output for a removed temporary, so the metrics go too)
    gone = [workdir / "results" / "table1.csv", workdir / "metrics" / "attention" / soa / "kitti_odometry" / "00.json",
            workdir / "metrics" / "baseline" / "none" / "kitti_odometry" / "00.json",
            workdir / "predictions" / "baseline" / "none" / "kitti_odometry" / "00.txt"]
    for p in gone:
        p.unlink()
    record = tmp_path / "submitted.txt"
    env_record = {"FAKE_SBATCH_RECORD": str(record)}
    os.environ.update(env_record)
    try:
        res = snakemake(workdir, "results/table1.csv", "--executor", "cluster-generic", "--jobs", "2",
                        "--cluster-generic-submit-cmd", str(REPO / "tests" / "cluster" / "fake_sbatch.sh"),
                        "--latency-wait", "5")
    finally:
        os.environ.pop("FAKE_SBATCH_RECORD")
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    submitted = sorted(line.split()[1] for line in record.read_text().splitlines())
    # the baseline's prediction, its metrics, the attention+soa metrics, the table: each a submitted job
    assert submitted == ["evaluate", "evaluate", "infer", "table"], submitted
    assert all(p.is_file() for p in gone)
    rows = _table(workdir, "table1")
    assert len(rows) == 5 and all(float(r["ate_m"]) >= 0 for r in rows)


def test_a_full_disk_stops_the_table_command_naming_the_file(workdir, small_disk, capsys, monkeypatch):
    from orbsfm.cli.main import main

    argv = _table_argv(workdir)
    out = small_disk.mount / "table1.csv"
    argv[argv.index("--out") + 1] = str(out)
    monkeypatch.chdir(workdir)
    assert main(["-q", *argv]) == 0
    before = {p.name: p.read_bytes() for p in small_disk.mount.iterdir()}
    assert sorted(before) == ["table1.csv", "table1.md", "table1.provenance.json"]
    small_disk.fill(leave=0)
    capsys.readouterr()
    assert main(["-q", *argv]) == 2
    err = [l for l in capsys.readouterr().err.splitlines() if l.strip()]
    # the CSV and the Markdown are renamed together once both are written: either may meet the full disk
    assert len(err) == 1 and any(f"{f}: no space left on the device" in err[0]
                                 for f in (out, out.with_suffix(".md"))), err
    # the previous table whole, no temporary beside it
    assert {p.name: p.read_bytes() for p in small_disk.mount.iterdir() if p.name != "filler"} == before
    small_disk.empty()
    assert main(["-q", *argv]) == 0
    assert (out.read_bytes(), out.with_suffix(".md").read_bytes()) == (before["table1.csv"], before["table1.md"])


def test_flipped_bytes_that_keep_size_and_time_are_named_by_audit(workdir):
    """The sidecars trust an artifact whose size and modification time are as recorded; a flip in
    place keeps both (tests/test_faults.py shows the trust rule missing it). audit hashes the bytes."""
    from conftest import first_chunk, flip_keeping_stat

    damaged = {"prepared_store": "prepared/kitti_odometry/00.zarr", "orb_cache": f"orb/{ORB_ID}/kitti_odometry/00.zarr",
               "checkpoint": "models/attention/checkpoint_best.pt"}
    chunks = {"prepared/kitti_odometry/00.zarr": "rgb", f"orb/{ORB_ID}/kitti_odometry/00.zarr": "records"}
    for kind, rel in damaged.items():
        target = workdir / rel
        if rel in chunks:
            target = first_chunk(target, chunks[rel])
        undo = flip_keeping_stat(target)
        try:
            res = _audit(workdir)
        finally:
            undo()
        assert res.returncode == 1, (kind, res.stdout[-1000:], res.stderr)
        assert f"{rel} is changed" in res.stderr, (kind, res.stderr)
    assert _audit(workdir).returncode == 0


TABLE1 = "results/table1.csv"


def _process_tree(pid: int) -> list[int]:
    """``pid`` and every process below it, from /proc."""
    children: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(d.name))
    tree, todo = [], [pid]
    while todo:
        p = todo.pop()
        tree.append(p)
        todo.extend(children.get(p, []))
    return tree


def _kill_dag(proc: subprocess.Popen) -> None:
    """SIGKILL Snakemake and every job below it, as a lost node or the OOM killer would: all
    stopped first, so that none starts another."""
    import signal

    for sig in (signal.SIGSTOP, signal.SIGSTOP, signal.SIGKILL):
        for p in _process_tree(proc.pid):
            try:
                os.kill(p, sig)
            except ProcessLookupError:
                pass
    proc.wait(timeout=60)


def _temporaries(wd: Path) -> list[str]:
    return sorted(str(p.relative_to(wd)) for p in wd.rglob(".*.tmp-*"))


def test_a_dag_killed_at_four_points_finishes_on_rerun_with_the_same_tables_from_read_only_data(
        workdir, tmp_path):
    """SIGKILL to Snakemake and its jobs while a store, a training, an SOA and a table are being
    written, on the way to Table I; after each, `snakemake --unlock` and the same command again.
    The raw downloads are read-only throughout (tests/conftest.py's read_only), as a shared KITTI
    copy is. The table, metrics and poses end up the unbroken run's to the byte, the checkpoints
    its weights to the bit, with no temporary left."""
    import time

    import torch

    from conftest import read_only
    from orbsfm.adapt.soa import SoaOptions

    wd = copy_workflow(tmp_path / "wd", "profiles")  # the user's folder: the default profile too
    # the unbroken run's rendered downloads, times kept (the synth jobs spared); every store is
    # made again, so that the trainings wait for them and the kills come in the DAG's order
    data = wd / "data"
    shutil.copytree(workdir / "data", data, symlinks=True)
    assert not any(rule.startswith("synth") for rule in planned(wd, None, TABLE1))
    before = sorted((str(p.relative_to(data)), p.stat().st_mtime_ns) for p in data.rglob("*"))
    soa = SoaOptions(iterations=1).adapt_id
    holds = [  # (what is being written, the file the writer holds before its rename, its rule)
        ("a zarr store", "prepared/kitti_odometry/00.zarr", "prepare_kitti_odometry"),
        ("a training checkpoint", "models/attention/train/checkpoint_latest.pt@2", "train"),
        ("an SOA's adapted weights", f"predictions/attention/{soa}/kitti_odometry/00.pt", "adapt"),
        ("a table", "results/table1.csv", "table"),
    ]
    with read_only(data) as enforced:
        if enforced:
            with pytest.raises(OSError):
                (data / "written_by_the_test").write_text("x")
        for i, (what, hold, rule) in enumerate(holds):
            cmd, env = snakemake_command(wd, TABLE1, "--cores", "2")
            output = tmp_path / f"killed_{i}.txt"  # a file, not a pipe: a full pipe would stall Snakemake
            with output.open("w") as f:
                proc = subprocess.Popen(cmd, cwd=wd, env={**env, "ORBSFM_HOLD_BEFORE_RENAME": hold},
                                        stdout=f, stderr=subprocess.STDOUT, text=True)
            start = time.monotonic()
            while (log := held_log(wd)) is None:
                assert proc.poll() is None, f"{what}: Snakemake ended before the hold: {output.read_text()[-3000:]}"
                assert time.monotonic() - start < 600, f"{what}: no hold after 10 minutes"
                time.sleep(0.2)
            if i == 0:  # a second Snakemake in the same folder is stopped by the lock
                second = snakemake(wd, TABLE1, "--cores", "1")
                assert second.returncode != 0 and "Directory cannot be locked" in second.stdout + second.stderr
            _kill_dag(proc)
            target = wd / hold.split("@")[0]
            if "@" in hold:  # the second checkpoint held: the first stands, whole
                from orbsfm.train.checkpoint import load_checkpoint

                assert load_checkpoint(target)["iteration"] == 1, what
            else:  # held before its rename: nothing under the real name
                assert not target.exists(), what
            assert [t for t in _temporaries(wd) if t.startswith(str(target.parent.relative_to(wd)))], what
            log.unlink()  # the rerun writes it again
            if i == 0:  # the killed Snakemake left its lock: the same command is refused until --unlock
                again = snakemake(wd, TABLE1, "--cores", "2")
                assert again.returncode != 0 and "Directory cannot be locked" in again.stdout + again.stderr
            assert snakemake(wd, "--unlock").returncode == 0
            if i == 0:  # the half-written store is not taken for finished (the others are absent)
                assert planned(wd, None, TABLE1)[rule] == 1, what
        res = snakemake(wd, TABLE1, "--cores", "2")
        assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
        assert sorted((str(p.relative_to(data)), p.stat().st_mtime_ns) for p in data.rglob("*")) == before
    assert _temporaries(wd) == []
    assert planned(wd, None, TABLE1) == {}
    for pattern in ("results/table1.*", "metrics/**/*.json", "predictions/**/*.txt", "models/*/checkpoint_*.pt"):
        ours = sorted(p.relative_to(wd) for p in wd.glob(pattern) if not p.name.endswith(".digest.json"))
        assert ours and set(ours) <= {p.relative_to(workdir) for p in workdir.glob(pattern)}, pattern
        for rel in ours:
            if rel.suffix == ".pt":  # a resumed run pickles the same values with other object sharing
                a, b = (torch.load(d / rel, weights_only=True) for d in (wd, workdir))
                assert a.keys() == b.keys() and a["iteration"] == b["iteration"], rel
                for net in ("depth_net", "pose_net"):
                    assert all(torch.equal(a[net][k], b[net][k]) for k in b[net]), (rel, net)
            elif rel.name != "table1.provenance.json":  # it holds the paths and times of its inputs
                assert (wd / rel).read_bytes() == (workdir / rel).read_bytes(), rel
