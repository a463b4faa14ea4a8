"""Training step time of the synthetic default at two commits, in one session.

    git worktree add /tmp/orbsfm-old <commit>
    for tree in /tmp/orbsfm-old .; do
        PYTHONPATH=$tree .venv/bin/python benchmarks/step_between_commits.py $tree baseline concat attention
    done

Imports ``orbsfm`` and ``bench_step.step_times`` from the tree given (it checks
that the package really comes from there) and times the tree's own
config/config.yaml training defaults on this checkout's prepared KITTI-raw
stores and ORB caches (``make demo`` leaves them): one thread, median of 10
steps after 2 warm-up steps. Run the trees one after the other, twice, and
compare like with like.
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

import yaml

HERE = Path(__file__).resolve().parents[1]


def main() -> None:
    root = Path(sys.argv[1]).resolve()
    sys.path.insert(0, str(root / "benchmarks"))
    import torch

    import orbsfm

    if not Path(orbsfm.__file__).resolve().is_relative_to(root):
        raise SystemExit(f"orbsfm comes from {orbsfm.__file__}, not {root}: set PYTHONPATH={root}")
    from bench_step import step_times

    from orbsfm.orb.params import OrbParams, orb_id

    torch.set_num_threads(1)
    config = yaml.safe_load((root / "config" / "config.yaml").read_text())
    prepared = sorted((HERE / "prepared" / "kitti_raw").glob("*.zarr"))
    oid = orb_id(OrbParams.from_mapping(config["orb"]))
    orb = [HERE / "orb" / oid / "kitti_raw" / p.name for p in prepared]
    for posenet in sys.argv[2:]:
        t = statistics.median(step_times({**config["training"]["defaults"], "posenet": posenet}, prepared, orb, 10))
        print(json.dumps({"tree": str(root), "posenet": posenet, "s_per_step": round(t, 3)}), flush=True)


if __name__ == "__main__":
    main()
