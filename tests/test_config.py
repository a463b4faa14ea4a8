"""Config validation: the shipped configs pass; mistakes get one clear line each."""

from __future__ import annotations

import copy

import yaml

import pytest

from conftest import REPO
from orbsfm.config import load_yaml, validate_config
from orbsfm.errors import ConfigError


@pytest.fixture
def default():
    return load_yaml(REPO / "config" / "config.yaml")


def test_shipped_configs_match_the_schema(default):
    validate_config(default, base_dir=REPO)
    validate_config(load_yaml(REPO / "config" / "kitti.yaml"), base_dir=REPO, check_paths=False)


def test_kitti_config_placeholder_roots_are_reported_by_key(default):
    with pytest.raises(ConfigError) as e:
        validate_config(load_yaml(REPO / "config" / "kitti.yaml"), base_dir=REPO)
    msg = str(e.value)
    for key in ("datasets.kitti_raw.root", "datasets.kitti_odometry.root", "datasets.vkitti2.root"):
        assert key in msg
    assert "'/path/to/kitti_raw' does not exist" in msg


def test_unknown_key_is_named_with_the_allowed_ones(default):
    bad = copy.deepcopy(default)
    bad["prepare"]["widht"] = 832
    with pytest.raises(ConfigError, match=r"prepare: unknown key\(s\) 'widht'; allowed: compression, height, interpolation, width"):
        validate_config(bad, base_dir=REPO)


def test_wrong_type_is_named_with_its_path(default):
    bad = copy.deepcopy(default)
    bad["datasets"]["kitti_raw"]["cameras"] = [2, "03"]
    with pytest.raises(ConfigError, match=r"datasets\.kitti_raw\.cameras\[0\]: 2 is not one of"):
        validate_config(bad, base_dir=REPO)
    bad = copy.deepcopy(default)
    bad["prepare"]["height"] = "256"
    with pytest.raises(ConfigError, match=r"prepare\.height: '256' has the wrong type, expected integer"):
        validate_config(bad, base_dir=REPO)
    bad["prepare"]["height"] = 32  # a multiple of 32 the DepthNet cannot take: named before any job
    with pytest.raises(ConfigError, match=r"prepare\.height: 32 is less than the minimum of 64"):
        validate_config(bad, base_dir=REPO)


def test_unquoted_yaml_date_is_caught(default):
    bad = copy.deepcopy(default)
    bad["synthetic"]["kitti_raw"]["date"] = 20110926  # what YAML makes of 2011_09_26
    with pytest.raises(ConfigError, match=r"synthetic\.kitti_raw\.date: 20110926 has the wrong type"):
        validate_config(bad, base_dir=REPO)


def test_missing_folder_and_file_outside_the_synthetic_root(default, tmp_path):
    bad = copy.deepcopy(default)
    bad["datasets"]["kitti_odometry"]["root"] = str(tmp_path / "nowhere")
    bad["datasets"]["kitti_raw"]["test_scenes"] = "config/splits/none.txt"
    with pytest.raises(ConfigError) as e:
        validate_config(bad, base_dir=REPO)
    assert f"datasets.kitti_odometry.root: folder '{tmp_path / 'nowhere'}' does not exist" in str(e.value)
    assert "datasets.kitti_raw.test_scenes: file 'config/splits/none.txt' does not exist" in str(e.value)


def test_synthetic_roots_need_not_exist_yet(default, tmp_path):
    import shutil

    shutil.copytree(REPO / "config", tmp_path / "config")
    assert not (tmp_path / "data").exists()
    validate_config(default, base_dir=tmp_path)  # the synth rules render them
    real = copy.deepcopy(default)
    del real["synthetic"]
    with pytest.raises(ConfigError, match="datasets.kitti_raw.root: folder 'data/synthetic/kitti_raw' does not exist"):
        validate_config(real, base_dir=tmp_path)


def test_snakemake_refuses_an_invalid_config_before_any_job(tmp_path):
    import subprocess
    import sys

    cfg = tmp_path / "bad.yaml"
    text = (REPO / "config" / "config.yaml").read_text().replace("interpolation: area", "interpolation: nearest")
    cfg.write_text(text)
    res = subprocess.run([sys.executable, "-m", "snakemake", "-n", "--configfile", str(cfg)], cwd=REPO,
                         capture_output=True, text=True)
    assert res.returncode != 0
    assert "prepare.interpolation: 'nearest' is not one of ['area', 'linear', 'cubic']" in res.stdout + res.stderr


def test_paper_tables_are_complete():
    """config/paper_tables.yaml: the paper's Tables I-III, every cell present; spot values from the PDF."""
    import yaml

    t = yaml.safe_load((REPO / "config" / "paper_tables.yaml").read_text())
    metrics = ("ate_m", "t_err_pct", "r_err_deg_per_100m")
    assert len(t["table1"]) == 8 and len(t["table2"]) == 4 and len(t["table3"]) == 6
    for row in t["table1"]:
        assert all(sorted(row[m]) == [f"{i:02d}" for i in range(11)] for m in metrics), row["method"]
    for row in t["table3"]:
        assert all(sorted(row[m][s]) == ["clone", "fog", "kitti", "morning"] for m in metrics for s in ("01", "20"))
    by = {r["method"]: r for r in t["table1"]}
    assert by["Ours (attention, with SOA)"]["ate_m"]["07"] == 3.52 and by["SC-SfMLearner"]["t_err_pct"]["01"] == 165.86
    # Table II's default row is Table I's attention + SOA on 07 and 09
    assert t["table2"][0]["ate_m"] == {"07": 3.52, "09": 7.15}
    assert {r["method"]: r for r in t["table3"]}["Ours"]["ate_m"]["20"]["fog"] == 10.61


def test_the_paper_config_sets_back_every_training_option_the_synthetic_default_sets():
    # Snakemake merges --configfile config/kitti.yaml over config/config.yaml key by
    # key: a training option set only in the synthetic default would leak into the
    # paper's runs.
    from orbsfm.train.options import RunOptions

    default = yaml.safe_load((REPO / "config" / "config.yaml").read_text())["training"]["defaults"]
    paper = yaml.safe_load((REPO / "config" / "kitti.yaml").read_text())["training"]["defaults"]
    assert sorted(set(default) - set(paper)) == []
    # the seeds too: the paper trains each run once, the synthetic default three times
    seeds = [yaml.safe_load((REPO / "config" / f).read_text())["training"]["seeds"] for f in ("config.yaml", "kitti.yaml")]
    assert seeds == [[0, 1, 2], [0]]
    opt = RunOptions.from_mapping(paper)
    assert (opt.depth_width, opt.pose_width, opt.pose_scale, opt.loss_scales) == (1.0, 1.0, (0.01, 0.01), 1)
    assert not opt.pose_mirror and not opt.pose_antisymmetric and opt.lr_at(0) == 1e-4


def test_the_paper_config_sets_back_every_soa_option_the_synthetic_default_sets():
    # the same merge: an SOA option of the synthetic default's `soa` setting would leak into the paper's
    from orbsfm.adapt.options import SoaOptions

    default = yaml.safe_load((REPO / "config" / "config.yaml").read_text())["adaptation"]
    paper = yaml.safe_load((REPO / "config" / "kitti.yaml").read_text())["adaptation"]
    for name, options in default.items():
        assert sorted(set(options) - set(paper.get(name, {}))) == [], name
    # the paper's setting: the paper's text (every default but k = 2 steps) inside the released loop
    from orbsfm.adapt.options import RELEASED_SOA_LOOP

    assert SoaOptions.from_mapping(paper["soa"]) == SoaOptions(iterations=2, **RELEASED_SOA_LOOP)


def test_the_paper_config_selects_every_released_behaviour():
    """config/kitti.yaml trains, densifies, extracts ORB and adapts as the released code does
    (each behaviour: README, 'Released behaviours'; checked against the release's own files by
    benchmarks/release_parity.py)."""
    from dataclasses import fields

    from orbsfm.adapt.options import RELEASED_SOA, SoaOptions
    from orbsfm.models.loss_options import RELEASED_LOSS, LossOptions
    from orbsfm.orb.params import OrbParams
    from orbsfm.train.options import RELEASED_TRAINING, RunOptions

    paper = yaml.safe_load((REPO / "config" / "kitti.yaml").read_text())
    opt = RunOptions.from_mapping(paper["training"]["defaults"])
    for name, value in RELEASED_TRAINING.items():
        assert getattr(opt, name) == value, name
    # every loss behaviour is the released one, and each of them differs from orbsfm's default
    assert opt.loss == RELEASED_LOSS
    differing = {f.name for f in fields(LossOptions) if getattr(RELEASED_LOSS, f.name) != getattr(LossOptions(), f.name)}
    assert differing == {"images", "identity_clamp", "grid", "in_image", "zeros_outside", "smooth",
                         "min_mask_entries", "scale_mode"}
    assert (opt.loss.auto_mask, opt.loss.padding, opt.loss_scales, opt.flip) == (True, "border", 1, True)
    assert (opt.lr, opt.batch_size, opt.iterations, opt.depth_encoder) == (1e-4, 4, 200_000, 50)
    assert OrbParams(**{k: v for k, v in paper["orb"].items()}).gray == "bgr"
    assert SoaOptions.from_mapping(paper["adaptation"]["released"]) == RELEASED_SOA
    assert (RELEASED_SOA.iterations, RELEASED_SOA.selection_loss, RELEASED_SOA.batchnorm, RELEASED_SOA.adapt,
            RELEASED_SOA.pairs) == (1, "photometric", "train", "all", "target_first")
    # the synthetic default keeps orbsfm's own choices (README: why each differs)
    default = RunOptions.from_mapping(yaml.safe_load((REPO / "config" / "config.yaml").read_text())["training"]["defaults"])
    assert default.loss == LossOptions() and default.flip_cx == "w-1-cx" and default.depth_batches == "snippet"


def test_the_effects_config_turns_every_knob_on_over_the_default(default):
    from snakemake.utils import update_config

    from orbsfm.synth.effects import Effects

    merged = copy.deepcopy(default)
    update_config(merged, load_yaml(REPO / "config" / "effects.yaml"))  # as --configfile merges it
    validate_config(merged, base_dir=REPO)
    effects = Effects.from_mapping(merged["synthetic"]["effects"])
    off = [k for k, v in effects.to_dict().items() if v == 0]
    assert off == [], f"config/effects.yaml leaves {off} off"
    assert merged["training"]["defaults"]["iterations"] == 1200 and merged["training"]["seeds"] == [0]
    assert merged["training"]["defaults"]["loss"] == {"still_share": 0.3, "still_share_from": 300}
    assert (merged["synthetic"]["kitti_raw"]["frames"], merged["datasets"]["kitti_raw"]["min_speed_mps"]) == (100, 0)
    assert merged["synthetic"]["kitti_raw"]["drives"] == default["synthetic"]["kitti_raw"]["drives"]
    assert merged["training"]["defaults"]["lr"] == default["training"]["defaults"]["lr"]  # the rest: the default's
    assert "effects" not in default["synthetic"]  # the default world stays clean (README, BENCHMARKS)
