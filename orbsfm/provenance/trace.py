"""Where every table number came from: a chain of content-hashed artifacts.

Each row of a table is traced back from its metric file:

    metrics -> prediction (+ record) -> adapted checkpoint -> trained checkpoint
    -> training config -> ORB caches (orb_id) -> prepared stores -> raw inputs

The links are read from what each stage already records (the HDF5 record's
attributes, the training ``config.yaml``, the zarr stores' attributes), so the
chain is the one that actually produced the file, not the one the config
would produce today. Artifacts shared by many rows (the training stores) are
stored and hashed once: the file is a graph, ``rows`` point into it.

Digests come from the sidecars each command left beside its outputs
(:mod:`orbsfm.provenance.sidecars`), trusted while size and modification time match:
a table build reads no artifact's bytes, only those of small files without a
sidecar (``rehash=True`` hashes everything, as before sidecars). Each
artifact also keeps ``made_from``, the input digests its producer recorded.

``audit`` re-hashes every artifact, checks each against the provenance file
and each ``made_from`` digest against the input's bytes, and reports the
first that does not hold.
"""

from __future__ import annotations

import datetime as dt
import json
import platform
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence


from orbsfm.errors import InputError
from orbsfm.io.readers import open_hdf5, read_json, read_yaml
from orbsfm.provenance.sidecars import DigestBook
from orbsfm.provenance.hashing import content_hash

FORMAT_VERSION = 1


@dataclass
class Artifact:
    """One file or folder in a chain: what it is, its hash, what it was made from."""

    path: str
    kind: str
    sha256: str
    inputs: list[str] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)
    made_from: dict[str, str] = field(default_factory=dict)  # input path -> sha256, as its producer recorded
    digest_from: str = "hashed"  # sidecar | input entry | confirmed | hashed: how the table build found sha256


def _store_attrs(path: Path) -> dict[str, Any]:
    meta = path / "zarr.json"
    if not meta.is_file():
        raise InputError(path, "not a zarr store (no zarr.json)")
    return read_json(meta, "zarr store metadata", expect=dict).get("attributes", {})


def _h5_attrs(path: Path) -> dict[str, Any]:
    with open_hdf5(path, "HDF5 record") as f:
        return {k: (v.item() if hasattr(v, "item") else v) for k, v in f.attrs.items()}


class ProvenanceGraph:
    """Artifacts by path, each digested once, and the table rows that point into them.

    Args:
        rehash: hash every artifact's bytes and ignore the digest sidecars.
    """

    def __init__(self, rehash: bool = False) -> None:
        self.artifacts: dict[str, Artifact] = {}
        self.rows: list[dict[str, Any]] = []
        self.book = DigestBook(rehash=rehash)

    # ---- adding artifacts
    def _learn(self, path: str | Path) -> None:
        """Read ``path``'s sidecar before its inputs are added: raw inputs have none of their own."""
        if str(path) not in self.artifacts:
            self.book.sidecar(path)

    def _add(self, path: str | Path, kind: str, inputs: Sequence[str] = (), **info: Any) -> str:
        key = str(path)
        if key not in self.artifacts:
            if not Path(key).exists():
                raise InputError(key, f"missing ({kind} named in a provenance chain)")
            n_hashed = len(self.book.hashed)
            sha = self.book.digest(key)
            side = self.book.sidecar(key)
            if len(self.book.hashed) == n_hashed:
                source = "sidecar" if side is not None else "input entry"
            else:  # read here: "confirmed" when the bytes matched a sidecar that a touch had made stale
                source = "confirmed" if key in self.book.confirmed else "hashed"
            self.artifacts[key] = Artifact(key, kind, sha, list(inputs), dict(info),
                                           side.input_digests() if side is not None else {}, source)
        return key

    def raw(self, path: str | Path) -> str:
        return self._add(path, "raw")

    def prepared_store(self, path: str | Path) -> str:
        path = str(path)
        if path in self.artifacts:
            return path
        self._learn(path)
        attrs = _store_attrs(Path(path))
        sources = attrs.get("provenance", {}).get("sources", {})
        inputs = [self.raw(p) for _, p in sorted(sources.items()) if p]
        return self._add(path, "prepared_store", inputs, dataset=attrs.get("dataset"),
                         sequence=attrs.get("sequence"), size=attrs.get("size"))

    def orb_store(self, path: str | Path) -> str:
        path = str(path)
        if path in self.artifacts:
            return path
        self._learn(path)
        attrs = _store_attrs(Path(path))
        inputs = [self.prepared_store(attrs["prepared_store"])] if attrs.get("prepared_store") else []
        return self._add(path, "orb_cache", inputs, orb_id=attrs.get("orb_id"), params=attrs.get("params"))

    def training_config(self, path: str | Path) -> str:
        path = str(path)
        if path in self.artifacts:
            return path
        self._learn(path)
        cfg = read_yaml(path, "training config", expect=dict)
        if "imported" in cfg:  # released weights (orbsfm import-checkpoint): the chain ends at their files
            inputs = [self._add(cfg["imported"][k]["path"], "released_checkpoint") for k in ("pose", "disp")]
            return self._add(path, "import_config", inputs, posenet=cfg["options"].get("posenet"))
        stores = list(cfg.get("train_stores", [])) + list(cfg.get("val_stores", []))
        inputs = []
        if cfg.get("manifest"):
            inputs.append(self._add(cfg["manifest"], "manifest"))
        orb_dir = cfg.get("orb_dir")
        if orb_dir and orb_dir != "none":
            inputs += [self.orb_store(Path(orb_dir) / f"{s}.zarr") for s in stores]
        inputs += [self.prepared_store(Path(cfg["prepared_dir"]) / f"{s}.zarr") for s in stores]
        opts = cfg.get("options", {})
        return self._add(path, "training_config", inputs, posenet=opts.get("posenet"), seed=opts.get("seed"),
                         iterations=opts.get("iterations"),
                         orb_id=Path(orb_dir).parent.name if orb_dir and orb_dir != "none" else None)

    def checkpoint(self, path: str | Path) -> str:
        path = str(path)
        if path in self.artifacts:
            return path
        config = Path(path).parent / "config.yaml"
        if not config.is_file():
            raise InputError(path, f"no training config beside the checkpoint ({config})")
        return self._add(path, "checkpoint", [self.training_config(config)])

    def prediction(self, path: str | Path) -> str:
        """A prediction file from a trained run: its record names the checkpoint and the stores."""
        path = str(path)
        if path in self.artifacts:
            return path
        record = Path(path).with_suffix(".h5")
        if not record.is_file():
            raise InputError(path, f"no HDF5 record beside the prediction ({record})")
        self._learn(path)
        attrs = _h5_attrs(record)
        made_from = [self.checkpoint(attrs["checkpoint"]), self.prepared_store(attrs["store"])]
        if attrs.get("orb"):
            made_from.append(self.orb_store(attrs["orb"]))
        adapted = Path(path).with_suffix(".pt")
        info: dict[str, Any] = {"adapt_id": attrs.get("adapt_id", "none"),
                                "code_version": json.loads(attrs.get("provenance") or "{}").get("git_commit")}
        if attrs.get("soa_options"):
            info["soa_options"] = json.loads(attrs["soa_options"])
        if adapted.is_file():
            made_from = [self._add(adapted, "adapted_checkpoint", made_from, **info)]
        inputs = [self._add(record, "record", made_from)] + made_from
        return self._add(path, "prediction", inputs, **info)

    def external_prediction(self, path: str | Path) -> str:
        return self._add(path, "external_prediction")

    def guess(self, path: str | Path, store: str | Path) -> str:
        return self._add(path, "constant_velocity", [self.prepared_store(store)])

    def ground_truth(self, path: str | Path, store: str | Path | None = None) -> str:
        return self._add(path, "ground_truth", [self.prepared_store(store)] if store else [])

    def metrics(self, path: str | Path, prediction: str, ground_truth: str) -> str:
        return self._add(path, "metrics", [prediction, ground_truth])

    def digest_summary(self) -> dict[str, Any]:
        """How the table build found its digests: counts by source and the bytes it hashed."""
        by: dict[str, int] = {}
        for a in self.artifacts.values():
            by[a.digest_from] = by.get(a.digest_from, 0) + 1
        return {"artifacts": len(self.artifacts), **by, "hashed_bytes": self.book.hashed_bytes}

    def facts(self, metrics: str | Path) -> dict[str, Any]:
        """Seed (of the training config) and code version (of the prediction's record) behind a metric file."""
        out: dict[str, Any] = {"seed": None, "code_version": None}
        todo, seen = [str(metrics)], set()
        while todo:  # breadth-first down the chain: the first prediction and training config met
            key = todo.pop(0)
            if key in seen or key not in self.artifacts:
                continue
            seen.add(key)
            art = self.artifacts[key]
            if art.kind == "prediction" and out["code_version"] is None:
                out["code_version"] = art.info.get("code_version")
            if art.kind == "training_config" and out["seed"] is None:
                out["seed"] = art.info.get("seed")
            todo += art.inputs
        return out

    def add_row(self, row: Mapping[str, Any], root: str) -> None:
        self.rows.append({"row": dict(row), "root": root})

    # ---- reading and writing
    def to_dict(self, tables: Mapping[str, str]) -> dict[str, Any]:
        return {"format_version": FORMAT_VERSION, "created_utc": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
                "tables": {p: content_hash(p) for p in tables.values()}, "code": code_version(),
                "libraries": library_versions(), "rows": self.rows,
                "artifacts": {k: asdict(v) for k, v in sorted(self.artifacts.items())}}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "ProvenanceGraph":
        g = cls()
        g.artifacts = {k: Artifact(**v) for k, v in data["artifacts"].items()}  # files before sidecars lack made_from
        g.rows = list(data["rows"])
        return g


def code_version() -> dict[str, Any]:
    import orbsfm
    from orbsfm.provenance.versions import git_commit

    commit = git_commit()
    return {"orbsfm": orbsfm.__version__, "git_commit": commit.removesuffix("-dirty") if commit else None,
            "dirty": bool(commit and commit.endswith("-dirty"))}


def library_versions() -> dict[str, str]:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for name in ("torch", "torchvision", "numpy", "opencv-python-headless", "zarr", "h5py", "snakemake", "matplotlib"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


# ---- audit
@dataclass
class Check:
    path: str
    kind: str
    status: str  # ok | changed | missing | unchained
    depth: int
    repeated: bool
    why: str = ""


@dataclass
class AuditResult:
    """What ``audit`` found: every artifact checked once, in the order printed."""

    tables: dict[str, str]
    checks: list[Check]
    lines: list[str]

    @property
    def first_mismatch(self) -> Check | None:
        return next((c for c in self.checks if c.status != "ok" and not c.repeated), None)

    @property
    def ok(self) -> bool:
        return self.first_mismatch is None and all(s == "ok" for s in self.tables.values())


def audit(data: Mapping[str, Any]) -> AuditResult:
    """Re-hash every artifact of a provenance file and print the chains as a tree.

    An artifact fails as ``changed`` when its bytes differ from the provenance
    file's digest, ``missing`` when it is gone, and ``unchained`` when its bytes
    differ from the digest that an artifact made from it recorded (its
    producer's sidecar said so at the time): a sidecar edited to match tampered
    bytes lets a table be rebuilt over them, but not the chain below it.
    """
    import os

    graph = ProvenanceGraph.from_dict(data)
    hashes: dict[str, str | None] = {}

    def current(path: str) -> str | None:
        if path not in hashes:
            hashes[path] = content_hash(path) if Path(path).exists() else None
        return hashes[path]

    by_norm = {os.path.normpath(k): k for k in graph.artifacts}
    expected: dict[str, list[tuple[str, str]]] = {}  # input -> [(consumer, digest it recorded)]
    for consumer, art in graph.artifacts.items():
        for inp, sha in art.made_from.items():
            key = by_norm.get(os.path.normpath(inp))
            if key is not None:
                expected.setdefault(key, []).append((consumer, sha))
    status: dict[str, str] = {}
    reasons: dict[str, str] = {}

    def check(path: str) -> str:
        if path not in status:
            art = graph.artifacts[path]
            now = current(path)
            if now is None:
                status[path] = "missing"
            elif now != art.sha256:
                status[path] = "changed"
            else:
                status[path] = "ok"
                for consumer, sha in expected.get(path, []):
                    if sha != now:
                        status[path] = "unchained"
                        reasons[path] = (f"{consumer} was made from other bytes ({sha[:19]}...); "
                                         f"these hash to {now[:19]}...")
                        break
        return status[path]

    tables = {}
    for p, h in data["tables"].items():
        tables[p] = "missing" if not Path(p).exists() else ("ok" if content_hash(p) == h else "changed")
    lines = [f"{p}  {s}" for p, s in tables.items()]
    checks: list[Check] = []
    shown: set[str] = set()

    def walk(path: str, prefix: str, last: bool, depth: int) -> None:
        art = graph.artifacts[path]
        s = check(path)
        repeated = path in shown
        branch = "└─ " if last else "├─ "
        extra = f" [orb_id {art.info['orb_id']}]" if art.info.get("orb_id") else ""
        mark = "ok" if s == "ok" else s.upper()
        lines.append(f"{prefix}{branch}{art.kind}: {path}{extra}  {mark}" + ("  (as above)" if repeated else ""))
        checks.append(Check(path, art.kind, s, depth, repeated, reasons.get(path, "")))
        if repeated:
            return
        shown.add(path)
        child_prefix = prefix + ("   " if last else "│  ")
        for i, child in enumerate(art.inputs):
            walk(child, child_prefix, i == len(art.inputs) - 1, depth + 1)

    for r in graph.rows:
        lines.append("row " + " ".join(f"{k}={v}" for k, v in r["row"].items()))
        walk(r["root"], "", True, 0)
    return AuditResult(tables, checks, lines)


def provenance_path(table_csv: str | Path) -> Path:
    p = Path(table_csv)
    return p.with_name(p.name.removesuffix(".csv") + ".provenance.json")


def trace(spec, rehash: bool = False) -> ProvenanceGraph:
    """The provenance graph of every cell of a table (:class:`orbsfm.tables.spec.TableSpec`);
    ``rehash``: hash every artifact instead of reading the digest sidecars."""
    graph = ProvenanceGraph(rehash=rehash)
    for cell in spec.cells:
        graph._learn(cell["metrics"])
        kind = cell.get("kind", "model")
        if kind == "model":
            pred = graph.prediction(cell["prediction"])
        elif kind == "constant_velocity":
            pred = graph.guess(cell["prediction"], cell["store"])
        else:
            pred = graph.external_prediction(cell["prediction"])
        gt_from = cell["store"] if cell.get("dataset") != "kitti_odometry" else None
        gt = graph.ground_truth(cell["ground_truth"], gt_from)
        root = graph.metrics(cell["metrics"], pred, gt)
        keys = ("method", "iterations", "selective", "frames", "sequence", "scene", "condition")
        graph.add_row({k: cell[k] for k in keys if k in cell}, root)
    return graph
