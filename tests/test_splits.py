"""Static-frame rule, the drive split and the training manifest."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import REPO
from orbsfm.core.splits import moving_frames, split_by_drive, training_drives
from orbsfm.prepare.manifest import build_manifest, read_drive_list, read_odometry_mapping


def test_moving_frames_drops_a_full_stop_and_thins_slow_motion():
    t = np.arange(12) * 0.1
    speed = np.array([5, 5, 5, 0, 0, 0, 0, 5, 5, 0.5, 0.5, 0.5])
    keep = moving_frames(speed, t, min_speed=1.0)
    # 0..2 moving; 3 still covers half the 2->3 interval (0.25 m >= 0.1 m); 4..6 stopped;
    # 7 and 8 moving; 0.5 m/s moves 0.05 m a frame, so every other slow frame reaches 0.1 m
    assert keep.tolist() == [0, 1, 2, 3, 7, 8, 9, 11]


def test_moving_frames_keeps_everything_above_the_threshold():
    t = np.arange(50) * 0.1037
    assert moving_frames(np.full(50, 1.0), t, 1.0).tolist() == list(range(50))
    assert moving_frames(np.zeros(50), t, 1.0).tolist() == [0]


def test_moving_frames_checks_shapes():
    with pytest.raises(ValueError, match=r"\(N,\)"):
        moving_frames(np.zeros(3), np.zeros(4), 1.0)


def test_split_by_drive_is_seeded_order_free_and_has_a_val_drive():
    drives = [f"2011_09_26_drive_{i:04d}" for i in (1, 5, 11, 14)]
    train, val = split_by_drive(drives, 0.1, 8964)
    assert len(val) == 1 and len(train) == 3 and not set(train) & set(val)
    assert split_by_drive(list(reversed(drives)), 0.1, 8964) == (train, val)
    many = [f"2011_09_30_drive_{i:04d}" for i in range(40)]
    train, val = split_by_drive(many, 0.1, 8964)
    assert len(val) == 4 and len(train) == 36
    assert split_by_drive(many, 0.1, 1)[1] != val


def test_training_drives_removes_test_scenes():
    assert training_drives(["a", "b", "c"], ["b", "z"]) == ["a", "c"]


def test_config_lists_state_the_facts():
    test = read_drive_list(REPO / "config" / "splits" / "eigen_test_scenes.txt")
    assert len(test) == 28 and len(set(test)) == 28
    mapping = read_odometry_mapping(REPO / "config" / "splits" / "odometry_to_raw.yaml")
    assert sorted(mapping) == [f"{i:02d}" for i in range(11)]
    m = build_manifest(["2011_09_30_drive_0033", "2011_09_30_drive_0027"], ["02", "03"], test, 0.0, 8964, mapping)
    # the paper's remark: odometry 01, 02, 06, 08, 09, 10 come from training drives
    assert m["odometry_overlapping_training_split"] == ["01", "02", "06", "08", "09", "10"]
    assert m["odometry_in_this_training_set"] == {"09": "2011_09_30_drive_0033"}
    assert m["excluded_test_drives"] == ["2011_09_30_drive_0027"]
    assert m["train"] == ["2011_09_30_drive_0033_02", "2011_09_30_drive_0033_03"]


def test_manifest_keeps_both_cameras_of_a_drive_together():
    drives = [f"2011_09_26_drive_{i:04d}" for i in range(1, 21)]
    m = build_manifest(drives, ["02", "03"], [], 0.1, 8964, {})
    for name in m["val"]:
        assert name[:-3] in m["val_drives"]
        assert f"{name[:-3]}_02" in m["val"] and f"{name[:-3]}_03" in m["val"]
    assert len(m["val_drives"]) == 2


def test_config_lists_match_the_reference_files(reference):
    ours = sorted(read_drive_list(REPO / "config" / "splits" / "eigen_test_scenes.txt"))
    theirs = sorted(l.strip() for l in (reference / "splits" / "eigen_test_scenes.txt").read_text().splitlines() if l.strip())
    assert ours == theirs
    mapping = read_odometry_mapping(REPO / "config" / "splits" / "odometry_to_raw.yaml")
    for line in (reference / "splits" / "odometry_to_raw_mapping.txt").read_text().splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[0].rstrip(":").isdigit():
            seq = parts[0].rstrip(":")
            entry = {k: v for k, v in mapping[seq].items() if k != "in_raw_release"}
            assert entry == {"drive": parts[1], "start": int(parts[2]), "end": int(parts[3])}, seq
