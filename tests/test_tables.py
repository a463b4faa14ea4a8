"""Tables, provenance and audit, figures: exact answers on hand-made inputs."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import REPO
from orbsfm.cli.main import main
from orbsfm.tables.build import build_table, paper_table, to_markdown
from orbsfm.provenance.hashing import content_hash
from orbsfm.provenance.trace import ProvenanceGraph, audit

PAPER = yaml.safe_load((REPO / "config" / "paper_tables.yaml").read_text())


# ---- hashing
def test_folder_hash_covers_names_and_bytes_not_times(tmp_path):
    d = tmp_path / "store.zarr"
    (d / "c").mkdir(parents=True)
    (d / "zarr.json").write_text("{}")
    (d / "c" / "0").write_bytes(b"\x00\x01")
    h = content_hash(d)
    assert h.startswith("sha256:") and len(h) == 7 + 64
    os.utime(d / "c" / "0", (1, 1))
    assert content_hash(d) == h  # modification times are not content
    (d / "c" / "0").write_bytes(b"\x00\x02")
    assert content_hash(d) != h
    (d / "c" / "0").write_bytes(b"\x00\x01")
    assert content_hash(d) == h
    (d / "c" / "0").rename(d / "c" / "1")
    assert content_hash(d) != h  # a renamed chunk is a different store
    with pytest.raises(FileNotFoundError, match="no such file"):
        content_hash(tmp_path / "nothing")


def test_file_hash_is_sha256_of_the_bytes(tmp_path):
    import hashlib

    f = tmp_path / "x.txt"
    f.write_bytes(b"orbsfm")
    assert content_hash(f) == "sha256:" + hashlib.sha256(b"orbsfm").hexdigest()


# ---- tables
def _metrics(path: Path, ate: float, t: float | None, r: float | None, turn: float = 0.0, turn_gt: float = 0.0) -> str:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"ate_m": ate, "t_err_pct": t, "r_err_deg_per_100m": r, "turn_deg": turn,
                                "turn_gt_deg": turn_gt, "frames": 100, "align": "7dof", "precision": "double",
                                "segment_lengths_m": [100.0, 200.0]}))
    return str(path)


def _table1_spec(tmp_path: Path) -> dict:
    cells = []
    values = {("baseline", "00"): (40.0, 6.0, 2.0), ("baseline", "01"): (30.0, None, None),
              ("attention+soa", "00"): (20.0, 7.0, 1.0), ("attention+soa", "01"): (35.0, 3.0, 4.0),
              ("constant velocity", "00"): (10.0, 1.0, 0.5), ("constant velocity", "01"): (50.0, 9.0, 9.0)}
    turns = {("baseline", "00"): 45.3, ("baseline", "01"): -3.0, ("attention+soa", "00"): 88.0,
             ("attention+soa", "01"): -20.5}  # the guess's turn is 0
    true = {"00": 90.0, "01": -21.0}
    for (method, seq), v in values.items():
        cells.append({"kind": "external", "method": method, "sequence": seq, "dataset": "kitti_odometry",
                      "metrics": _metrics(tmp_path / method / f"{seq}.json", *v, turns.get((method, seq), 0.0),
                                          true[seq])})
    return {"table": "table1", "cells": cells}


def test_table1_rows_hold_every_metric_and_the_protocol(tmp_path):
    t = build_table(_table1_spec(tmp_path))
    rows = list(csv.DictReader(t.to_csv().splitlines()))
    assert [(r["method"], r["sequence"]) for r in rows][:2] == [("baseline", "00"), ("baseline", "01")]
    assert rows[0]["ate_m"] == "40.0" and rows[0]["t_err_pct"] == "6.0" and rows[1]["t_err_pct"] == ""
    assert rows[0]["align"] == "7dof" and rows[0]["frames_evaluated"] == "100"
    assert rows[0]["segment_lengths_m"] == "100 200"
    assert list(rows[0]) == ["method", "sequence", "ate_m", "t_err_pct", "r_err_deg_per_100m", "turn_deg",
                             "turn_gt_deg", "run", "adapt_id", "align", "precision", "segment_lengths_m",
                             "frames_evaluated", "seed", "code_version"]
    assert (rows[0]["turn_deg"], rows[0]["turn_gt_deg"]) == ("45.3", "90.0")
    assert (rows[-1]["method"], rows[-1]["turn_deg"], rows[-1]["turn_gt_deg"]) == ("constant velocity", "0.0", "-21.0")


def test_markdown_shows_each_methods_turn_beside_the_true_one(tmp_path):
    t = build_table(_table1_spec(tmp_path))
    for synthetic in (False, True):
        md = to_markdown(t, PAPER, synthetic=synthetic)
        turn = md.split("## Total turn (degrees, predicted / true)")[1].split("## The paper's values")[0]
        assert "| Method | Metric | 00 | 01 |" in turn
        assert "| baseline | Turn (deg) | +45.3 / +90.0 | -3.0 / -21.0 |" in turn
        assert "| attention+soa | Turn (deg) | +88.0 / +90.0 | -20.5 / -21.0 |" in turn
        assert "| constant velocity | Turn (deg) | +0.0 / +90.0 | +0.0 / -21.0 |" in turn
        assert "**" not in turn


def test_table_refuses_a_metric_file_without_turns(tmp_path):
    from orbsfm.errors import InputError

    old = tmp_path / "m.json"
    old.write_text(json.dumps({"ate_m": 1.0, "t_err_pct": 2.0, "r_err_deg_per_100m": 3.0}))
    with pytest.raises(InputError, match="m.json.*no turn_deg, turn_gt_deg"):
        build_table({"table": "table1", "cells": [{"method": "x", "sequence": "00", "metrics": str(old)}]})


def test_markdown_bolds_the_best_method_and_subtracts_the_paper(tmp_path):
    t = build_table(_table1_spec(tmp_path))
    md = to_markdown(t, PAPER, synthetic=False)
    ours = md.split("## The paper's values")[0]
    # 00 ATE: attention+soa 20.0 beats baseline 40.0; the guess (10.0) is a reference and never bold
    assert "| attention+soa | ATE (m) | **20.000** | 35.000 |" in ours
    assert "| baseline | ATE (m) | 40.000 | **30.000** |" in ours
    assert "| constant velocity | ATE (m) | 10.000 | 50.000 |" in ours
    diff = md.split("## Ours minus the paper's")[1]
    # baseline -> SC-SfMLearner (00: 108.77, 6 - 12.39 = -6.39); attention+soa -> Ours (attention, with SOA)
    assert "| baseline | ATE (m) | -68.77 | -519.41 |" in diff
    assert "|  | Trans. err. (%) | -6.39 | n/a |" in diff
    assert "| attention+soa | ATE (m) | -14.63 | +17.91 |" in diff
    assert "Synthetic data" not in md and "No difference between ours and the paper's" not in md


def test_synthetic_tables_show_the_paper_beside_but_no_difference(tmp_path):
    """The synthetic sequences share only their names with KITTI's: no difference is printed."""
    t = build_table(_table1_spec(tmp_path))
    md = to_markdown(t, PAPER, synthetic=True)
    assert "Synthetic data" in md and "## The paper's values" in md
    assert "| Ours (attention, with SOA) | ATE (m) |" in md  # the paper's own values, for reading beside
    assert "Ours minus the paper's" not in md and "ours -> the paper's row" not in md
    assert "No difference between ours and the paper's is shown" in md.split("## The paper's values")[1]
    assert "## Ours minus the paper's (ours -> the paper's row:" in to_markdown(t, PAPER, synthetic=False)


def test_paper_tables_parse_into_cells():
    t1, t2, t3 = (paper_table(n, PAPER) for n in ("table1", "table2", "table3"))
    assert t1[("Ours (attention, with SOA)",)][("07",)] == {"ate_m": 3.52, "t_err_pct": 2.39, "r_err_deg_per_100m": 2.24}
    assert t2[(2, False, 3)][("09",)]["ate_m"] == 16.01
    assert t3[("Ours",)][("01", "fog")]["ate_m"] == 1.18 and len(t3[("Ours",)]) == 8


def test_table_refuses_a_metric_file_without_metrics(tmp_path):
    from orbsfm.errors import InputError

    bad = tmp_path / "m.json"
    bad.write_text(json.dumps({"ate_m": 1.0}))
    with pytest.raises(InputError, match="m.json.*no t_err_pct"):
        build_table({"table": "table1", "cells": [{"method": "x", "sequence": "00", "metrics": str(bad)}]})


# ---- provenance and audit on a hand-made chain
def test_audit_passes_untouched_and_names_the_first_changed_artifact(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name, text in (("raw.txt", "raw"), ("gt.txt", "gt"), ("pred.txt", "pred"), ("m.json", "{}"),
                       ("table.csv", "a,b\n")):
        Path(name).write_text(text)
    g = ProvenanceGraph()
    raw = g.raw("raw.txt")
    pred = g._add("pred.txt", "prediction", [raw])
    root = g.metrics("m.json", pred, g.ground_truth("gt.txt"))
    g.add_row({"method": "x", "sequence": "00"}, root)
    g.add_row({"method": "y", "sequence": "00"}, root)  # shared chain: hashed once, printed once
    data = g.to_dict({"csv": "table.csv"})
    assert set(data["artifacts"]) == {"raw.txt", "gt.txt", "pred.txt", "m.json"}
    res = audit(data)
    assert res.ok and sum("(as above)" in line for line in res.lines) == 1
    Path("raw.txt").write_text("tampered")
    res = audit(data)
    assert not res.ok and (res.first_mismatch.path, res.first_mismatch.status) == ("raw.txt", "changed")
    Path("raw.txt").unlink()
    assert audit(data).first_mismatch.status == "missing"
    # the command line: exit 1, the artifact named on stderr
    Path("table.provenance.json").write_text(json.dumps(data))
    assert main(["audit", "table.csv"]) == 1
    assert "raw.txt is missing" in capsys.readouterr().err
    Path("raw.txt").write_text("raw")
    assert main(["audit", "table.csv"]) == 0
    Path("table.csv").write_text("a,b\n1,2\n")
    assert main(["audit", "table.csv"]) == 1
    assert "table.csv is changed" in capsys.readouterr().err


def test_audit_without_provenance_names_the_missing_file(tmp_path, capsys):
    assert main(["audit", str(tmp_path / "table1.csv")]) == 2
    assert "table1.provenance.json" in capsys.readouterr().err


# ---- figures
def test_trajectory_figure_reports_the_ate_of_the_metrics(tmp_path):
    from orbsfm.core.trajectory import ate, constant_velocity
    from orbsfm.figures.trajectories import plot_trajectories

    n = 30
    gt = np.tile(np.eye(4), (n, 1, 1))
    yaw = np.linspace(0, np.pi / 2, n)
    gt[:, 0, 3], gt[:, 2, 3] = 10 * (1 - np.cos(yaw)), 10 * np.sin(yaw)
    gt[:, 0, 0] = gt[:, 2, 2] = np.cos(yaw)
    gt[:, 0, 2], gt[:, 2, 0] = np.sin(yaw), -np.sin(yaw)
    guess = constant_velocity(n)
    scaled = gt.copy()
    scaled[:, :3, 3] *= 2
    ates = plot_trajectories(gt, {"constant velocity": guess, "truth x2": scaled}, tmp_path / "t.png")
    assert ates["constant velocity"] == pytest.approx(ate(guess, gt, "7dof"), abs=1e-12) and ates["constant velocity"] > 0.5
    assert ates["truth x2"] == pytest.approx(0.0, abs=1e-9)  # a scaled copy aligns exactly under 7-DoF
    assert (tmp_path / "t.png").read_bytes()[:4] == b"\x89PNG"


def test_attention_map_puts_the_weight_where_the_key_is():
    import torch

    from orbsfm.figures.attention import attention_map

    w = torch.full((1, 8, 8, 8), 1 / 8)  # 8 heads, 8 ORB queries, 2x4 keys
    w[:, :, :, 7] += 1.0  # the bottom-right key
    m = attention_map(w, (2, 4), (64, 128))
    assert m.shape == (1, 64, 128) and float(m.min()) == 0.0 and float(m.max()) == pytest.approx(1.0)
    assert m[0, 48:, 96:].mean() > 0.6 and m[0, :16, :32].mean() < 0.01
    with pytest.raises(ValueError, match="do not make a 3x3 grid"):
        attention_map(w, (3, 3), (64, 128))


# ---- seeds: tables over several trainings, the claims
def _seeded_spec(tmp_path: Path) -> dict:
    """Two runs x 2 seeds x 2 routes, SOA (steps 1) and the BatchNorm-only control (steps 0) of the
    attention run, and the guess; every ATE chosen so that the spreads are exact."""
    guess = {"00": 2.0, "01": 4.0}
    none = {("baseline", 0, "00"): 1.0, ("baseline", 1, "00"): 1.2, ("baseline", 0, "01"): 2.0,
            ("baseline", 1, "01"): 2.8, ("attention", 0, "00"): 0.4, ("attention", 1, "00"): 0.6,
            ("attention", 0, "01"): 0.8, ("attention", 1, "01"): 1.2}
    cells = []

    def cell(method, run, seed, seq, ate, **keys):
        folder = run if seed == 0 else f"{run}-seed{seed}"
        cells.append({"kind": "model", "method": method, "sequence": seq, "dataset": "kitti_odometry", "run": folder,
                      "adapt_id": keys.get("adaptation", "none"), "base_run": run, "seed": seed,
                      "posenet": run, "metrics": _metrics(tmp_path / method / f"{seed}_{seq}.json", ate, 1.0, 1.0),
                      **keys})

    for (run, seed, seq), ate in none.items():
        cell(run, run, seed, seq, ate, adaptation="none", soa_steps=None)
    for (run, seed, seq), ate in none.items():
        if run == "attention":
            cell("attention+soa", run, seed, seq, ate * 0.5, adaptation="soa", soa_steps=1)
            cell("attention+bn", run, seed, seq, ate * 0.8, adaptation="bn", soa_steps=0)
    for seq, ate in guess.items():
        cells.append({"kind": "constant_velocity", "method": "constant velocity", "sequence": seq,
                      "dataset": "kitti_odometry", "run": None, "adapt_id": None,
                      "metrics": _metrics(tmp_path / "cv" / f"{seq}.json", ate, 1.0, 1.0)})
    return {"table": "table1", "cells": cells}


def test_a_cell_over_seeds_is_mean_and_standard_deviation_with_n(tmp_path):
    t = build_table(_seeded_spec(tmp_path))
    rows = list(csv.DictReader(t.to_csv().splitlines()))
    assert len(rows) == 4 * 4 + 2  # tidy: one CSV row per seed and route
    assert [r["seed"] for r in rows[:4]] == ["0", "1", "0", "1"]
    s = t.stat(("baseline",), ("00",), "ate_m")
    assert (s.mean, round(s.std, 12), s.n) == (1.1, round(0.2 / 2 ** 0.5, 12), 2)
    assert t.cell(("attention",), ("01",), "ate_m") == 1.0
    md = to_markdown(t, None, synthetic=True)
    assert "| baseline (2 seeds) | ATE (m) | 1.100 ± 0.141 | 2.400 ± 0.566 |" in md
    assert "| constant velocity | ATE (m) | 2.000 | 4.000 |" in md  # one value: no spread, no seed count
    # 00: attention+soa 0.25 ± 0.071 beats the control 0.40 ± 0.113 by 0.15 > 0.113: bold
    assert "| attention+soa (2 seeds) | ATE (m) | **0.250 ± 0.071** | **0.500 ± 0.141** |" in md
    assert "mean ± standard deviation over the row's training seeds" in md


def test_a_best_within_the_spread_is_not_bold():
    from orbsfm.tables.build import best_beyond_spread
    from orbsfm.tables.stats import Spread

    assert best_beyond_spread({"a": Spread(1.0, 0.3, 3), "b": Spread(1.2, 0.1, 3)}) is None  # 0.2 < 0.3
    assert best_beyond_spread({"a": Spread(1.0, 0.1, 3), "b": Spread(1.2, 0.1, 3)}) == "a"
    assert best_beyond_spread({"a": Spread(1.0, 0.0, 1), "b": Spread(1.0, 0.0, 1)}) is None  # a tie
    assert best_beyond_spread({"b": Spread(5.0, 9.0, 3)}) == "b" and best_beyond_spread({}) is None
    assert Spread.of([1.0, 2.0, 3.0]) == Spread(2.0, 1.0, 3) and Spread.of([]) is None


def test_the_claims_state_each_comparison_with_its_spread_in_plain_words(tmp_path):
    md = to_markdown(build_table(_seeded_spec(tmp_path)), None, synthetic=True)
    claims = md.split("## The paper's claims, as this table measures them")[1]
    # ATE / guess: attention 0.2, 0.3, 0.2, 0.3 (0.25 ± 0.058), baseline 0.5, 0.6, 0.5, 0.7 (0.575 ± 0.096)
    assert ("**ORB guidance, attention against baseline**, without adaptation: ATE / the guess's ATE "
            "0.250 ± 0.058 against 0.575 ± 0.096 (n = 4: 2 seeds x 2 routes); attention is lower by more than "
            "the spread (-0.325, spread 0.096).") in claims
    # paired ratios: SOA 0.5 everywhere, the control 0.8: log 0.8 / log 0.5 = 32 % of the gain
    assert ("**SOA, attention+soa against attention** (paired by seed and route): ATE ratio 0.500 ± 0.000 "
            "(n = 4: 2 seeds x 2 routes): lowers the ATE by more than the spread. The BatchNorm statistics "
            "alone (bn) give 32% of this gain in log ATE") in claims
    assert "**the BatchNorm-only control, attention+bn against attention**" in claims
    assert "ratio 0.800 ± 0.000" in claims


def test_the_claims_say_within_the_spread_when_it_is(tmp_path):
    spec = _seeded_spec(tmp_path)
    for c in spec["cells"]:  # baseline 0.5, 0.2 of the guess on both routes (0.35 ± 0.17): attention's 0.25 within
        if c.get("base_run") == "baseline" and c.get("adaptation") == "none":
            _metrics(Path(c["metrics"]), {0: 0.5, 1: 0.2}[c["seed"]] * (2.0 if c["sequence"] == "00" else 4.0),
                     1.0, 1.0)
    claims = to_markdown(build_table(spec), None, synthetic=True).split("## The paper's claims")[1]
    assert "attention is lower, within the spread: not separated (-0.100, spread 0.173)" in claims


def test_seeds_train_every_run_once_per_seed_and_the_tables_read_them_all():
    from orbsfm.config import seed_runs, training_runs
    from orbsfm.tables.spec import table_config, table_specs

    cfg = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    cfg["training"]["seeds"] = [0, 4, 7]
    runs = training_runs(cfg["training"])
    assert list(runs)[:3] == ["baseline", "baseline-seed4", "baseline-seed7"] and len(runs) == 9
    assert [runs[f"attention{s}"]["seed"] for s in ("", "-seed4", "-seed7")] == [0, 4, 7]
    assert runs["attention-seed4"]["posenet"] == "attention" and runs["attention-seed4"]["iterations"] == 400
    assert seed_runs(cfg["training"], "imported_run") == [("imported_run", None)]
    cfg["training"]["seeds"] = [3]  # the run's own seed (0) not among them: every folder named by its seed
    assert list(training_runs(cfg["training"]))[0] == "baseline-seed3"
    cfg["training"]["seeds"] = [0, 4, 7]
    specs = table_specs(table_config(cfg))
    t1 = [c for c in specs["table1"].cells if c["method"] == "attention" and c["sequence"] == "00"]
    assert [(c["run"], c["seed"], c["seed_index"]) for c in t1] == [("attention", 0, 0), ("attention-seed4", 4, 1),
                                                                     ("attention-seed7", 7, 2)]
    assert "models/attention-seed7/checkpoint_best.pt" in specs["table1"].inputs()
    assert {c["run"] for c in specs["table2"].cells} == {"attention", "attention-seed4", "attention-seed7"}
    del cfg["training"]["seeds"]
    assert [c["run"] for c in table_specs(table_config(cfg))["table1"].cells if c["method"] == "attention"] == [
        "attention", "attention"]  # no seeds: one training a run, as before


def test_seed_names_and_repeats_are_refused():
    from orbsfm.config import validate_config
    from orbsfm.errors import ConfigError

    cfg = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    cfg["training"]["seeds"] = [0, 1, 1]
    cfg["training"]["runs"]["x-seed2"] = {"posenet": "baseline"}
    with pytest.raises(ConfigError) as e:
        validate_config(cfg, base_dir=REPO)
    assert "training.seeds: [0, 1, 1] names a seed twice" in str(e.value)
    assert "training.runs.x-seed2: with training.seeds, '-seed' in a run name is kept" in str(e.value)


def test_the_claims_split_each_methods_rpe_by_moving_vehicles_in_view(tmp_path):
    spec = _seeded_spec(tmp_path)
    assert "Moving vehicles" not in to_markdown(build_table(spec), None, synthetic=True)  # no split: no line
    # attention without SOA: 0.2 m with vehicles in view, 0.1 m without, on every seed and route except
    # one (0.3 against 0.1): ratios 2, 2, 2, 3 (2.25 ± 0.5); the baseline: 0.1 against 0.1 everywhere
    for c in spec["cells"]:
        if c.get("adaptation") != "none":
            continue
        path = Path(c["metrics"])
        m = json.loads(path.read_text())
        odd = c["base_run"] == "attention" and c["seed"] == 1 and c["sequence"] == "01"
        on = 0.1 if c["base_run"] == "baseline" else (0.3 if odd else 0.2)
        m["dynamic_split"] = {"share_threshold": 0.005, "pairs": [10, 89], "rpe_trans_m": [on, 0.1],
                              "rpe_rot_deg": [0.5, 0.2]}
        path.write_text(json.dumps(m))
    claims = to_markdown(build_table(spec), None, synthetic=True).split("## The paper's claims")[1]
    assert "cover at least 0.5% of the pair's first frame" in claims
    assert ("- **Moving vehicles, attention**: RPE 0.2250 ± 0.0500 m on the frame pairs with vehicles that drive "
            "in view (40 pairs) against 0.1000 ± 0.0000 m on the others; ratio 2.25 ± 0.50 (n = 4: 2 seeds x "
            "2 routes): larger with vehicles in view, by more than the spread.") in claims
    assert "ratio 1.00 ± 0.00 (n = 4: 2 seeds x 2 routes): within the spread of equal." in claims
    assert "Moving vehicles, attention+soa" not in claims  # its files hold no split


def test_a_control_that_raises_the_ate_is_said_to(tmp_path):
    spec = _seeded_spec(tmp_path)
    for c in spec["cells"]:  # the control at 1.25x no adaptation: log 1.25 / log 0.5 = -32 % of SOA's gain
        if c.get("adaptation") == "bn":
            m = json.loads(Path(c["metrics"]).read_text())
            m["ate_m"] = m["ate_m"] / 0.8 * 1.25
            Path(c["metrics"]).write_text(json.dumps(m))
    claims = to_markdown(build_table(spec), None, synthetic=True).split("## The paper's claims")[1]
    assert ("The BatchNorm statistics alone (bn) raise the ATE, by 32% of this gain in log ATE; the gradient "
            "steps give all of the gain and make up for that.") in claims
