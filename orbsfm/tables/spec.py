"""What each table is: its rows, its columns and the cells it needs, from the config.

One model serves both sides, as ``RunOptions`` does for training: the workflow
asks :func:`table_specs` which files a table needs (:meth:`TableSpec.inputs`),
and ``orbsfm table`` builds the same specification from the same config
section (:func:`table_config`) before reading the cells' metric files.

A cell is one method (or SOA variant) on one sequence, a dict naming its metric
file and the prediction, ground truth and store it came from. The tables differ
only in which of a cell's fields name a row and a column (:data:`LAYOUTS`).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from orbsfm.adapt.options import SoaOptions
from orbsfm.config import imported_networks, seed_runs
from orbsfm.errors import InvalidValueError
from orbsfm.protocol import protocol

CONDITION_LETTERS = {"kitti": "K", "clone": "C", "fog": "F", "morning": "M"}  # Table III's column heads


def method_label(run: str, adaptation: str) -> str:
    """``attention`` without SOA, ``attention+soa`` with the setting named ``soa``."""
    return run if adaptation in ("none", None) else f"{run}+{adaptation}"


@dataclass(frozen=True)
class Layout:
    """How one table is laid out: the cell fields that name a row and a column, and its headings.

    Attributes:
        rows, cols: cell fields naming a row / a column.
        title: the paper's caption.
        row_heads: Markdown headings of the row fields.
        by_method: rows are methods, matched to the paper's by their ``ours:``
            entry; otherwise rows are SOA settings, matched field by field.
    """

    rows: tuple[str, ...]
    cols: tuple[str, ...]
    title: str
    row_heads: tuple[str, ...]
    by_method: bool = True

    def col_header(self, col: tuple) -> str:
        return " ".join(CONDITION_LETTERS.get(v, v) if k == "condition" else str(v) for k, v in zip(self.cols, col))

    def row_header(self, row: tuple) -> list[str]:
        return [("yes" if v else "no") if isinstance(v, bool) else str(v) for v in row]


LAYOUTS = {
    "table1": Layout(("method",), ("sequence",), "Table I: KITTI odometry", ("Method",)),
    "table2": Layout(("iterations", "selective", "frames"), ("sequence",), "Table II: SOA ablation",
                     ("Iterations", "Selective", "Frames"), by_method=False),
    "table3": Layout(("method",), ("scene", "condition"), "Table III: generalisation to vKITTI2", ("Method",)),
}
TABLES = tuple(LAYOUTS)


TABLE_CONFIG_KEYS = ("tables", "adaptation", "evaluation", "synthetic", "trained", "seeds", "posenets", "datasets")


def table_config(config: Mapping[str, Any]) -> dict[str, Any]:
    """The part of a workflow config the tables are made from (what ``orbsfm table --config`` takes)."""
    datasets = config.get("datasets", {})
    return {"tables": config.get("tables", {}), "adaptation": config.get("adaptation", {}),
            "evaluation": config.get("evaluation", {}), "synthetic": config.get("synthetic") is not None,
            "trained": "training" in config,
            # {run: [[model folder, seed], ...]}: the seeds each configured run is trained with
            "seeds": {run: [list(x) for x in seed_runs(config.get("training"), run)]
                      for run in [*(config.get("training") or {}).get("runs", {}), *config.get("imported", {})]},
            # {run: PoseNet}: what the claims compare (ORB-guided PoseNets against the baseline)
            "posenets": {**{run: {**(config.get("training") or {}).get("defaults", {}), **entry}.get("posenet", "attention")
                            for run, entry in (config.get("training") or {}).get("runs", {}).items()},
                         **{run: imported_networks(e)["posenet"] for run, e in config.get("imported", {}).items()}},
            "datasets": {"kitti_odometry": datasets.get("kitti_odometry"), "vkitti2": datasets.get("vkitti2")}}


def soa_settings(table_cfg: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """{adapt_id: options mapping} of the named SOA settings and of Table II's variants."""
    out = {SoaOptions.from_mapping(v).adapt_id: dict(v) for v in table_cfg["adaptation"].values()}
    for merged, options in _table2_variants(table_cfg):
        out[options.adapt_id] = merged
    return out


def _table2_variants(table_cfg: Mapping[str, Any]) -> list[tuple[dict[str, Any], Any]]:
    """[(options mapping, SoaOptions)] of Table II: the base setting updated by each variant."""
    t2 = table_cfg["tables"].get("table2")
    if not t2:
        return []
    out = []
    for variant in t2["variants"]:
        merged = {**table_cfg["adaptation"][t2["base"]], **variant}
        out.append((merged, SoaOptions.from_mapping(merged)))
    return out


def slug(label: str) -> str:
    """A method label as a folder name."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", label)


def ground_truth_path(table_cfg: Mapping[str, Any], dataset: str, sequence: str) -> str:
    """The odometry download's poses/NN.txt (what the paper's evaluator reads), else a store's poses."""
    if dataset == "kitti_odometry":
        return f"{table_cfg['datasets']['kitti_odometry']['root']}/poses/{sequence}.txt"
    return f"groundtruth/{dataset}/{sequence}.txt"


@dataclass
class TableSpec:
    """One table: its name, its cells and where the paper's values are."""

    name: str
    cells: list[dict[str, Any]]
    paper: str | None = None
    synthetic: bool = False
    protocol: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.name not in LAYOUTS:
            raise InvalidValueError(f"unknown table {self.name!r}; expected one of {list(LAYOUTS)}")

    @classmethod
    def from_mapping(cls, spec: Mapping[str, Any]) -> "TableSpec":
        """From its JSON form ``{"table", "cells", "paper", "synthetic", "protocol"}``."""
        return cls(spec["table"], [dict(c) for c in spec["cells"]], spec.get("paper"), bool(spec.get("synthetic")),
                   dict(spec.get("protocol", {})))

    @property
    def layout(self) -> Layout:
        return LAYOUTS[self.name]

    def inputs(self) -> list[str]:
        """Every file a number of the table depends on: metrics, predictions and their records,
        adapted weights, the trained checkpoint and its config, ground truth, stores, the paper's values."""
        files: list[str] = [self.paper] if self.paper else []
        for c in self.cells:
            files += [c["metrics"], c["prediction"], c["ground_truth"]]
            if c["kind"] != "external":
                files.append(c["store"])
            if c["kind"] == "model":
                files += [c["prediction"].removesuffix(".txt") + ".h5", f"models/{c['run']}/checkpoint_best.pt",
                          f"models/{c['run']}/config.yaml"]
                if c["adapt_id"] != "none":
                    files.append(c["prediction"].removesuffix(".txt") + ".pt")
        return list(dict.fromkeys(files))


class _Cells:
    """Builds the cells of one config's tables."""

    def __init__(self, table_cfg: Mapping[str, Any]) -> None:
        self.cfg = table_cfg
        settings = {name: SoaOptions.from_mapping(v) for name, v in table_cfg["adaptation"].items()}
        self.adapt_of = {name: o.adapt_id for name, o in settings.items()}
        self.steps_of = {name: o.iterations for name, o in settings.items()}  # 0: the BatchNorm-only control

    def seeds(self, run: str) -> list[tuple[int, str, int | None]]:
        """[(seed index, model folder, seed)] of a configured run (one, seed None, if the config
        predates the seeds)."""
        return [(i, folder, seed) for i, (folder, seed) in enumerate(self.cfg.get("seeds", {}).get(run, [[run, None]]))]

    def model(self, run: str, adapt_id: str, dataset: str, sequence: str, **keys: Any) -> dict[str, Any]:
        return dict(kind="model", run=run, adapt_id=adapt_id, dataset=dataset, sequence=sequence,
                    metrics=f"metrics/{run}/{adapt_id}/{dataset}/{sequence}.json",
                    prediction=f"predictions/{run}/{adapt_id}/{dataset}/{sequence}.txt",
                    ground_truth=ground_truth_path(self.cfg, dataset, sequence),
                    store=f"prepared/{dataset}/{sequence}.zarr", **keys)

    def methods(self, methods: list[str], sequences: list[tuple[str, str, dict]], with_guess: bool
                ) -> list[dict[str, Any]]:
        """Cells of `run/adaptation` methods (and the constant-velocity guess) on (dataset, sequence, keys)."""
        cells = []
        for m in methods:
            run, adaptation = m.split("/")
            adapt_id = "none" if adaptation == "none" else self.adapt_of[adaptation]
            steps = None if adaptation == "none" else self.steps_of[adaptation]
            for dataset, seq, keys in sequences:
                for i, folder, seed in self.seeds(run):
                    cells.append(self.model(folder, adapt_id, dataset, seq, method=method_label(run, adaptation),
                                            base_run=run, posenet=self.cfg.get("posenets", {}).get(run),
                                            adaptation=adaptation, soa_steps=steps, seed=seed, seed_index=i, **keys))
        if with_guess:
            for dataset, seq, keys in sequences:
                cells.append(self.model("constant_velocity", "none", dataset, seq, method="constant velocity", **keys)
                             | {"kind": "constant_velocity", "run": None, "adapt_id": None})
        return cells

    def external(self, label: str, folder: str, dataset: str, sequence: str) -> dict[str, Any]:
        return dict(kind="external", method=label, run=None, adapt_id=None, dataset=dataset, sequence=sequence,
                    metrics=f"metrics/external/{slug(label)}/{dataset}/{sequence}.json",
                    prediction=f"{folder}/{sequence}.txt", ground_truth=ground_truth_path(self.cfg, dataset, sequence),
                    store=f"prepared/{dataset}/{sequence}.zarr")

    def table1(self, t: Mapping[str, Any]) -> list[dict[str, Any]]:
        odo = self.cfg["datasets"]["kitti_odometry"]
        seqs = [("kitti_odometry", s, {}) for s in (odo["sequences"] if odo else [])]
        cells = self.methods(t["methods"], seqs, t.get("constant_velocity", False))
        for label, folder in t.get("external", {}).items():
            cells += [self.external(label, folder, dataset, s) for dataset, s, _ in seqs]
        return cells

    def table2(self, t: Mapping[str, Any]) -> list[dict[str, Any]]:
        return [self.model(folder, o.adapt_id, "kitti_odometry", s, iterations=o.iterations,
                           selective=o.selective, frames=o.snippet_length, base_run=t["run"], seed=seed,
                           seed_index=i)
                for _, o in _table2_variants(self.cfg) for s in t["sequences"] for i, folder, seed in self.seeds(t["run"])]

    def table3(self, t: Mapping[str, Any]) -> list[dict[str, Any]]:
        vk2 = self.cfg["datasets"]["vkitti2"]
        seqs = [("vkitti2", f"Scene{sc}_{c}", {"scene": sc, "condition": c})
                for sc in (vk2["scenes"] if vk2 else []) for c in (vk2["conditions"] if vk2 else [])]
        for sc, where in t.get("kitti", {}).items():
            dataset, seq = where.split("/")
            seqs.append((dataset, seq, {"scene": sc, "condition": "kitti"}))
        return self.methods(t["methods"], seqs, t.get("constant_velocity", False))


def table_specs(table_cfg: Mapping[str, Any]) -> dict[str, TableSpec]:
    """The configured tables that have cells, by name (from :func:`table_config`'s mapping)."""
    if not table_cfg["trained"]:
        return {}
    build = _Cells(table_cfg)
    specs = {}
    for name in TABLES:
        t = table_cfg["tables"].get(name)
        cells = getattr(build, name)(t) if t else []
        if cells:
            specs[name] = TableSpec(name, cells, table_cfg["tables"].get("paper"), table_cfg["synthetic"],
                                    protocol(table_cfg["evaluation"]))
    return specs
