"""The workflow through Snakemake's SLURM executor on a real one-node SLURM cluster.

``tests/cluster/slurm_up.sh`` installs slurm-wlm and munge (apt-get) when they
are missing, starts munged, slurmctld and slurmd, and stops them at the end.
The runner is ``.venv-slurm`` (``make slurm-venv``: Snakemake and
snakemake-executor-plugin-slurm 2.8.0, pinned in requirements-slurm.lock); the
jobs' ``orbsfm`` commands come from the test's own environment, on PATH.

The tiny world's Table I (synth, prepare, ORB, manifest, two trainings,
inference, SOA, the guess, evaluation, the table) runs through SLURM with the
test profile (its short jobs in three group jobs, the trainings alone), and is
compared with the session's local run of the same world (``tiny_dag`` in
conftest.py, which tests/test_workflow.py uses too). During the SLURM run the
attention training job is cancelled with ``scancel`` while it writes its
second checkpoint (held before its rename by ``ORBSFM_HOLD_BEFORE_RENAME``, as
in the kill test), so the first one stands to resume from. Marked ``slurm``;
skipped, with the reason, only where the Debian packages cannot be installed
(no root, no apt-get, no registry).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from tiny_dag import TINY_CONFIG, copy_workflow, held_log

pytestmark = [pytest.mark.slurm, pytest.mark.workflow]

REPO = Path(__file__).resolve().parents[1]
UP = REPO / "tests" / "cluster" / "slurm_up.sh"
PROFILE = REPO / "tests" / "cluster" / "slurm-profile"
RUNNER = REPO / ".venv-slurm" / "bin" / "snakemake"
TARGET = "results/table1.csv"
TINY = yaml.safe_load((REPO / TINY_CONFIG).read_text())
# the attention training is cancelled while it writes its second checkpoint (of 2 steps, one a step)
HOLD = "models/attention/train/checkpoint_latest.pt@2"
SUBMITTED = re.compile(r"submitted with SLURM jobid (\d+)")


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    if os.geteuid() != 0 or shutil.which("apt-get") is None and shutil.which("slurmctld") is None:
        pytest.skip("the SLURM test cluster needs root and apt-get (or slurm-wlm and munge installed)")
    state = tmp_path_factory.mktemp("slurm")
    res = subprocess.run(["bash", str(UP), "start", str(state)], capture_output=True, text=True)
    if res.returncode == 3:
        pytest.skip(f"slurm-wlm and munge cannot be installed here: {res.stderr.strip()[-500:]}")
    assert res.returncode == 0, res.stdout + res.stderr
    conf = res.stdout.strip().splitlines()[-1]
    yield {**os.environ, "SLURM_CONF": conf}
    subprocess.run(["bash", str(UP), "stop", str(state)], capture_output=True)


def _env(base: dict[str, str]) -> dict[str, str]:
    # the jobs' `orbsfm` is this test's; the runner's bin goes first (the workflow puts it there too)
    path = os.pathsep.join([str(RUNNER.parent), str(Path(sys.executable).parent), base["PATH"]])
    env = {**base, "PATH": path}
    env.pop("VIRTUAL_ENV", None)
    return env


def _cmd(snakemake: str, workdir: Path, *args: str) -> list[str]:
    return [snakemake, TARGET, "-s", str(workdir / "Snakefile"), "-d", str(workdir), *args,
            "--configfile", str(workdir / TINY_CONFIG)]


def _metrics(workdir: Path) -> dict[str, dict]:
    out = {}
    for p in sorted((workdir / "metrics").rglob("*.json")):
        if p.name.endswith(".digest.json"):  # sidecars: they hold times
            continue
        m = json.loads(p.read_text())
        out[p.relative_to(workdir).as_posix()] = {k: v for k, v in m.items() if k not in ("gt", "pred")}
    return out


def _squeue(env: dict[str, str]) -> dict[str, tuple[str, str]]:
    """Every job the cluster still knows (finished ones for MinJobAge): id -> (state, comment)."""
    res = subprocess.run(["squeue", "-h", "--states=all", "-o", "%i|%T|%k"], capture_output=True, text=True,
                         env=env, check=True)
    return {i: (state, comment) for i, state, comment in (line.split("|", 2) for line in res.stdout.splitlines())}


@pytest.fixture(scope="module")
def runs(cluster, tiny_dag, tmp_path_factory):
    if not RUNNER.exists():
        pytest.fail(f"{RUNNER} is missing: `make slurm-venv` creates it (`make test` does)")
    remote = copy_workflow(tmp_path_factory.mktemp("remote"))
    log = (remote / "snakemake.out").open("w")
    t0 = time.monotonic()
    # every job sees the hold; only the attention training's second checkpoint matches it, and
    # the resubmitted job resumes from the first, so its own first write is not held
    proc = subprocess.Popen(_cmd(str(RUNNER), remote, "--profile", str(PROFILE)), stdout=log,
                            stderr=subprocess.STDOUT, env={**_env(cluster), "ORBSFM_HOLD_BEFORE_RENAME": HOLD},
                            cwd=remote)
    cancelled = None
    try:  # cancel the attention training once it holds its second checkpoint
        while proc.poll() is None and cancelled is None:
            if held_log(remote) is not None:
                for job, (state, comment) in _squeue(cluster).items():
                    if state == "RUNNING" and comment.startswith("rule_train_wildcards_attention"):
                        subprocess.run(["scancel", job], env=cluster, check=True)
                        cancelled = job
            time.sleep(0.2)
        code = proc.wait(timeout=900)
    finally:
        if proc.poll() is None:
            proc.kill()
        log.close()
    wall = time.monotonic() - t0
    out = (remote / "snakemake.out").read_text()
    assert code == 0, out[-4000:]
    again = subprocess.run(_cmd(str(RUNNER), remote, "--profile", str(PROFILE)), capture_output=True,
                           text=True, env=_env(cluster), cwd=remote)
    return {"local": tiny_dag["reference"], "remote": remote, "log": out, "cancelled": cancelled, "again": again,
            "jobs": _squeue(cluster), "wall": wall}


def _submissions(log: str) -> tuple[list[set[tuple[str, str]]], list[str]]:
    """What the executor submitted: per SLURM job, the (rule, jobid) pairs it ran (one, or a group
    job's), and the SLURM job ids, both in the order of the log."""
    units, ids = [], []
    for block in re.split(r"^Execute \d+ jobs\.\.\.$", log, flags=re.M)[1:]:
        subs = SUBMITTED.findall(block)
        if not subs:
            continue
        head = block[:block.rfind("has been submitted")]  # a failed job's log dump comes after
        for part in re.split(r"^(?=\[[^\]]+\] Group job |rule \w+:$)", head, flags=re.M):
            jobs = set(re.findall(r"^(?:    )?rule (\w+):\n(?:.*\n)*?\s+jobid: (\d+)$", part, re.M))
            if jobs:
                units.append(jobs)
        ids += subs
    return units, ids


def test_every_job_ran_as_a_slurm_job(runs):
    units, ids = _submissions(runs["log"])
    planned = re.search(r"^total\s+(\d+)$", runs["log"], re.M)
    assert planned and len(units) == len(ids), (len(units), ids)  # one SLURM job a unit: a job or a group job
    ran = set().union(*units)
    assert len({jobid for _, jobid in ran}) == int(planned.group(1)), sorted(ran)  # every planned job, once
    # the profile's 3 group jobs (data, predict, report), and the trainings alone: 2, and the resubmitted one
    assert sum(len(u) > 1 for u in units) == 3 and [len(u) for u in units].count(1) == 3, units
    assert len(ids) == len(set(ids))
    known = runs["jobs"]
    assert set(ids) <= set(known), set(ids) - set(known)
    states = sorted(known[i][0] for i in ids)
    assert states.count("CANCELLED") == 1 and states.count("COMPLETED") == len(ids) - 1, states
    rules = {rule for rule, _ in ran}
    assert {"train", "infer", "adapt", "evaluate", "table", "orb", "prepare_kitti_raw"} <= rules, rules


def test_a_cancelled_training_is_resubmitted_and_resumes(runs):
    assert runs["cancelled"] is not None, "the attention training finished before it could be cancelled"
    # two SLURM jobs trained attention: the cancelled one, then its resubmission, which completed
    ids = SUBMITTED.findall(runs["log"])
    attention = sorted((int(i), runs["jobs"][i][0]) for i in ids
                       if runs["jobs"][i][1].startswith("rule_train_wildcards_attention"))
    assert attention == [(int(runs["cancelled"]), "CANCELLED"), (attention[1][0], "COMPLETED")], attention
    assert "resumed models/attention/train/checkpoint_latest.pt at iteration" in (
        runs["remote"] / "logs" / "train" / "attention.log").read_text()
    # the resumed run logged every step once, with the losses of the unbroken local run
    def losses(root):
        import csv

        with open(root / "models" / "attention" / "log.csv") as f:
            return [{k: r[k] for k in ("iteration", "total", "photometric", "val_total")} for r in csv.DictReader(f)]
    remote = losses(runs["remote"])
    assert remote == losses(runs["local"])
    steps = [int(r["iteration"]) for r in remote if r["total"]]  # the others: validation rows
    assert steps == list(range(1, TINY["training"]["defaults"]["iterations"] + 1)), steps
    # nothing half-written anywhere: no temporaries of the killed job, every output complete
    left = [p for p in runs["remote"].rglob(".*.tmp-*")]
    assert left == [], left


def test_slurm_outputs_equal_the_local_run(runs):
    local, remote = _metrics(runs["local"]), _metrics(runs["remote"])  # the local run built Tables I-III
    assert len(remote) == 5 and {k: local[k] for k in remote} == remote
    for rel in ("models/baseline/checkpoint_best.pt", "models/attention/checkpoint_best.pt"):
        import torch

        a = torch.load(runs["local"] / rel, weights_only=True)["pose_net"]
        b = torch.load(runs["remote"] / rel, weights_only=True)["pose_net"]
        assert all(torch.equal(a[k], b[k]) for k in a), rel
    pl = json.loads((runs["local"] / "results" / "table1.provenance.json").read_text())
    pr = json.loads((runs["remote"] / "results" / "table1.provenance.json").read_text())
    assert pl["rows"] == pr["rows"]
    same = {k for k, a in pl["artifacts"].items() if a["kind"] in ("metrics", "prediction", "ground_truth")}
    assert {k: pl["artifacts"][k]["sha256"] for k in same} == {k: pr["artifacts"][k]["sha256"] for k in same}


def test_a_second_invocation_submits_nothing(runs):
    again = runs["again"]
    assert again.returncode == 0, again.stderr[-2000:]
    assert "Nothing to be done" in again.stderr + again.stdout
    assert not SUBMITTED.search(again.stderr + again.stdout)


def test_the_slurm_profile_plans_the_paper_dag(tmp_path, cluster):
    """``--profile profiles/slurm`` loads with the pinned plugin and plans Tables I-III at paper scale."""
    from paper_scale import TABLES, job_counts, make_workdir, plan_command

    configfile = make_workdir(tmp_path)
    cmd = plan_command(tmp_path, configfile)
    cmd = [str(RUNNER), *cmd[3:cmd.index("--")], "--profile", str(REPO / "profiles" / "slurm"), *cmd[cmd.index("--"):]]
    res = subprocess.run(cmd, capture_output=True, text=True, env=_env(cluster), cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    jobs = job_counts(res.stdout)
    assert TABLES == ("results/table1.csv", "results/table2.csv", "results/table3.csv")
    assert jobs["train"] == 3 and jobs["table"] == 3 and jobs["adapt"] == 45 and jobs["infer"] == 45, jobs
