"""Did a change leave the numbers alone? Compare two finished workflow folders value by value.

    .venv/bin/python benchmarks/compare_runs.py BEFORE_DIR AFTER_DIR

For a refactor that must not change behaviour: run ``make demo`` (or any target)
in a checkout before and one after, then compare. Every file under
``results/``, ``metrics/`` and ``predictions/`` is compared, except what records
when, where and by which commit a file was made: digest sidecars and
``*.provenance.json`` are skipped, a table CSV's ``code_version`` column, an
HDF5 record's ``provenance`` attribute and a checkpoint's zip layout (torch
names the archive after the temporary file) are not compared; their data are.
NaN equals NaN. Prints one line a differing file and a summary; exits 1 if any differ.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

SKIP_SUFFIXES = (".digest.json", ".provenance.json", ".png", ".jpg", ".html")
STAMP_COLUMNS = {"code_version"}


def _same_values(a, b) -> bool:
    import torch

    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same_values(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_same_values(x, y) for x, y in zip(a, b))
    if torch.is_tensor(a):
        return torch.is_tensor(b) and a.shape == b.shape and bool(torch.equal(a, b) or torch.equal(a.isnan(), b.isnan()) and torch.equal(a.nan_to_num(), b.nan_to_num()))
    return a == b


def _h5_same(a: Path, b: Path) -> bool:
    import h5py

    with h5py.File(a) as fa, h5py.File(b) as fb:
        names_a, names_b = [], []
        fa.visit(names_a.append)
        fb.visit(names_b.append)
        if sorted(names_a) != sorted(names_b):
            return False
        for name in names_a:
            oa, ob = fa[name], fb[name]
            if {k: str(v) for k, v in oa.attrs.items() if k != "provenance"} != \
                    {k: str(v) for k, v in ob.attrs.items() if k != "provenance"}:
                return False
            if isinstance(oa, h5py.Dataset):
                va, vb = oa[()], ob[()]
                if isinstance(va, np.ndarray):
                    if not np.array_equal(va, vb, equal_nan=va.dtype.kind in "fc"):
                        return False
                elif va != vb:
                    return False
    return True


def _csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return [{k: v for k, v in row.items() if k not in STAMP_COLUMNS} for row in csv.DictReader(f)]


def same(a: Path, b: Path) -> bool:
    """Whether two files hold the same values (see the module docstring)."""
    if not b.exists():
        return False
    if a.suffix == ".h5":
        return _h5_same(a, b)
    if a.suffix == ".pt":
        import torch

        return _same_values(torch.load(a, map_location="cpu", weights_only=False),
                            torch.load(b, map_location="cpu", weights_only=False))
    if a.suffix == ".csv":
        return _csv_rows(a) == _csv_rows(b)
    return a.read_bytes() == b.read_bytes()


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.split("\n\n")[1].strip(), file=sys.stderr)
        return 2
    before, after = (Path(p) for p in argv)
    files = sorted(p.relative_to(before) for top in ("results", "metrics", "predictions") if (before / top).is_dir()
                   for p in (before / top).rglob("*") if p.is_file() and not p.name.endswith(SKIP_SUFFIXES))
    extra = sorted(p.relative_to(after) for top in ("results", "metrics", "predictions") if (after / top).is_dir()
                   for p in (after / top).rglob("*") if p.is_file() and not p.name.endswith(SKIP_SUFFIXES)
                   and not (before / p.relative_to(after)).exists())
    differ = [f for f in files if not same(before / f, after / f)]
    for f in differ:
        print(f"differs: {f}")
    for f in extra:
        print(f"only in {after}: {f}")
    print(f"{len(files)} files compared, {len(differ)} differ, {len(extra)} only in {after}")
    return 1 if differ or extra else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
