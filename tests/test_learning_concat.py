"""Training learns: the synthetic default's concat PoseNet (RGB and the ORB tensor stacked) on
routes it never saw (tests/learning_check.py says what it must get right, and why one file a PoseNet)."""

from __future__ import annotations

import pytest

from learning_check import check_a_default_run_learns

pytestmark = pytest.mark.learning


def test_a_default_concat_run_learns_direction_and_turn_on_unseen_routes(learning_stores, tmp_path):
    check_a_default_run_learns("concat", learning_stores, tmp_path)
