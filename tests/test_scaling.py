"""The paper-scale DAG (config/kitti.yaml) planned on a fake KITTI tree of empty files."""

from __future__ import annotations

from paper_scale import N_TRAIN_DRIVES, job_counts, make_workdir, timed_plan

# How long planning takes is a benchmark (benchmarks/bench_planning.py), not a test.


def test_the_paper_scale_dag_plans_every_job(tmp_path):
    configfile = make_workdir(tmp_path)
    res, _, _ = timed_plan(tmp_path, configfile)
    assert res.returncode == 0, res.stderr[-3000:]
    jobs = job_counts(res.stdout)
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
    assert jobs["total"] == sum(n for rule, n in jobs.items() if rule != "total")
    assert not any(rule.startswith("synth") for rule in jobs)
