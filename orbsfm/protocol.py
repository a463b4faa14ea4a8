"""The evaluation protocol's names and defaults, in one place (no imports: the CLI parser reads it)."""

from __future__ import annotations

ALIGNMENTS = ("none", "scale", "6dof", "7dof")
PAPER_ALIGNMENT = "7dof"  # the paper's protocol: kitti-odom-eval --align 7dof
PRECISIONS = ("double", "devkit")  # kitti-odom-eval's float64, or the C++ devkit's float32
DEVKIT_LENGTHS_M = (100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0)  # the KITTI devkit's segments


def protocol(evaluation: dict | None) -> dict:
    """A config's ``evaluation`` section with every default filled in."""
    return {"align": PAPER_ALIGNMENT, "precision": PRECISIONS[0], "segment_lengths": list(DEVKIT_LENGTHS_M),
            **(evaluation or {})}
