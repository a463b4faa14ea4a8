# Shared helpers: config validation, sequence lists, paths (included first).
import json
import os
import shlex
from functools import lru_cache
import sys
from pathlib import Path

sys.path.insert(0, str(Path(workflow.basedir)))  # the orbsfm package beside this Snakefile
# Jobs run `orbsfm` from the environment that runs Snakemake, activated or not
# (`.venv/bin/snakemake ...` from a plain shell): its bin/ goes first on their PATH.
envvars:
    "PATH",


os.environ["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])

from orbsfm.config import validate_config
from orbsfm.evaluate.protocol import protocol as evaluation_protocol
from orbsfm.orb.params import OrbParams, orb_id
from orbsfm.tools.sources import stage_sources

# Snakemake's validate() prints jsonschema's message without the key path; ours names it.
validate_config(config, source="config")

ENV = "../../envs/orbsfm.yaml"
SYN = config.get("synthetic")
RAW = config["datasets"].get("kitti_raw")
ODO = config["datasets"].get("kitti_odometry")
VK2 = config["datasets"].get("vkitti2")
PREP = config["prepare"]
SIZE = f"{PREP['width']}x{PREP['height']}"
ORB = OrbParams.from_mapping(config["orb"])
ORB_ID = orb_id(ORB)


def sources(entry):
    """The package files a stage runs (see orbsfm/tools/sources.py), as paths
    beside this Snakefile, so they resolve from any --directory."""
    return [str(Path(workflow.basedir) / p) for p in stage_sources(entry)]


def read_list(path):
    return [l.split("#")[0].strip() for l in open(path) if l.split("#")[0].strip()]


def kitti_raw_all_drives():
    """Every drive of the (real or synthetic) download, test drives included."""
    if RAW is None:
        return []
    if RAW["drives"] != "auto":
        return sorted(RAW["drives"])
    if SYN is not None and Path(RAW["root"]).resolve() == (Path(SYN["root"]) / "kitti_raw").resolve():
        date = SYN["kitti_raw"]["date"]
        return [f"{date}_drive_{d}" for d in SYN["kitti_raw"]["drives"]]
    from orbsfm.io.kitti_raw import list_drives

    return list_drives(RAW["root"])


def kitti_raw_train_drives():
    test = set(read_list(RAW["test_scenes"]))
    return [d for d in kitti_raw_all_drives() if d not in test]


def prepared_stores():
    out = []
    if RAW is not None:
        out += expand("prepared/kitti_raw/{drive}_{camera}.zarr", drive=kitti_raw_train_drives(), camera=RAW["cameras"])
    if ODO is not None:
        out += expand("prepared/kitti_odometry/{sequence}.zarr", sequence=ODO["sequences"])
    if VK2 is not None:
        out += expand("prepared/vkitti2/Scene{scene}_{condition}.zarr", scene=VK2["scenes"], condition=VK2["conditions"])
    return out


def orb_stores():
    """The sparse ORB cache of every prepared store, under the configured orb_id."""
    return [str(Path("orb", ORB_ID, Path(p).relative_to("prepared"))) for p in prepared_stores()]


def parent(path, levels=1):
    """Folder ``levels`` above ``path`` (params derived from inputs, not hard-coded)."""
    p = Path(str(path))
    for _ in range(levels):
        p = p.parent
    return str(p)


IMPORTED = config.get("imported", {})


def run_options(run):
    """JSON options of one training run: defaults updated by the run's own entry (imported: its PoseNet)."""
    import json

    if run in IMPORTED:
        e = IMPORTED[run]
        return json.dumps({"posenet": e.get("posenet", "attention"), "depth_encoder": e.get("depth_encoder", 50)})
    opts = {**config["training"]["defaults"], **config["training"]["runs"][run]}
    return json.dumps(opts, sort_keys=True)


def kitti_raw_training_stores(kind):
    """Prepared or ORB stores of every train and val drive (the manifest's inputs)."""
    root = "prepared" if kind == "prepared" else f"orb/{ORB_ID}"
    return expand(f"{root}/kitti_raw/{{drive}}_{{camera}}.zarr", drive=kitti_raw_train_drives(), camera=RAW["cameras"])


# ---- test time: which sequences, which SOA settings
EVAL = evaluation_protocol(config.get("evaluation"))  # align, precision, segment_lengths
# a prepared store -> a KITTI pose file (`orbsfm export-poses` / `constant-velocity`)
STORE_POSES_INPUT = dict(store="prepared/{dataset}/{sequence}.zarr", src=sources("orbsfm.cli.inspect"))
RUNS = [*config.get("training", {}).get("runs", {}), *config.get("imported", {})]
SETTINGS = config.get("adaptation", {})
TABLES = config.get("tables", {})


def soa_id(options):
    from orbsfm.adapt.options import SoaOptions

    return SoaOptions.from_mapping(options).adapt_id


def table2_variants():
    """[(options mapping, SoaOptions)] of Table II: the base setting updated by each variant."""
    from orbsfm.adapt.options import SoaOptions

    t2 = TABLES.get("table2")
    if not t2:
        return []
    out = []
    for v in t2["variants"]:
        merged = {**SETTINGS[t2["base"]], **v}
        out.append((merged, SoaOptions.from_mapping(merged)))
    return out


def soa_settings():
    """{adapt_id: options mapping} of the named SOA settings and Table II's variants."""
    out = {soa_id(v): v for v in SETTINGS.values()}
    out.update({o.adapt_id: m for m, o in table2_variants()})
    return out


ADAPT = soa_settings()
ADAPT_OF = {name: soa_id(v) for name, v in SETTINGS.items()}  # setting name -> adapt_id


@lru_cache(maxsize=None)
def run_uses_orb(run):
    from orbsfm.train.options import RunOptions

    return RunOptions.from_mapping(json.loads(run_options(run))).uses_orb


def test_orb_input(w):
    """The test sequence's ORB store, for runs whose PoseNet reads ORB."""
    return [f"orb/{ORB_ID}/{w.dataset}/{w.sequence}.zarr"] if run_uses_orb(w.run) else []


def test_orb_arg(w, input):
    return f"--orb {input.orb}" if input.orb else ""


def ground_truth_path(dataset, sequence):
    """The odometry download's poses/NN.txt (what the paper's evaluator reads), else a store's poses."""
    if dataset == "kitti_odometry":
        return f"{ODO['root']}/poses/{sequence}.txt"
    return f"groundtruth/{dataset}/{sequence}.txt"


def ground_truth_file(w):
    return ground_truth_path(w.dataset, w.sequence)


# ---- tables: one cell = one method (or SOA variant) on one sequence
def slug(label):
    import re

    return re.sub(r"[^A-Za-z0-9_.-]+", "_", label)


def model_cell(run, adapt_id, dataset, sequence, **keys):
    return dict(kind="model", run=run, adapt_id=adapt_id, dataset=dataset, sequence=sequence,
                metrics=f"metrics/{run}/{adapt_id}/{dataset}/{sequence}.json",
                prediction=f"predictions/{run}/{adapt_id}/{dataset}/{sequence}.txt",
                ground_truth=ground_truth_path(dataset, sequence), store=f"prepared/{dataset}/{sequence}.zarr", **keys)


def method_cells(methods, sequences, with_guess, **keys_of):
    """Cells of `run/adaptation` methods (and the constant-velocity guess) on (dataset, sequence, keys)."""
    from orbsfm.tables.build import method_label

    cells = []
    for m in methods:
        run, adaptation = m.split("/")
        adapt_id = "none" if adaptation == "none" else ADAPT_OF[adaptation]
        for dataset, seq, keys in sequences:
            cells.append(model_cell(run, adapt_id, dataset, seq, method=method_label(run, adaptation),
                                    adaptation=adaptation, **keys))
    if with_guess:
        for dataset, seq, keys in sequences:
            cells.append(model_cell("constant_velocity", "none", dataset, seq, method="constant velocity", **keys)
                         | {"kind": "constant_velocity", "run": None, "adapt_id": None})
    return cells


@lru_cache(maxsize=None)
def _table_cells(name):
    t = TABLES.get(name)
    if not t or "training" not in config:
        return []
    if name == "table1":
        seqs = [("kitti_odometry", s, {}) for s in (ODO["sequences"] if ODO else [])]
        cells = method_cells(t["methods"], seqs, t.get("constant_velocity", False))
        for label, folder in t.get("external", {}).items():
            for dataset, s, keys in seqs:
                cells.append(dict(kind="external", method=label, run=None, adapt_id=None, dataset=dataset,
                                  sequence=s, metrics=f"metrics/external/{slug(label)}/{dataset}/{s}.json",
                                  prediction=f"{folder}/{s}.txt", ground_truth=ground_truth_path(dataset, s),
                                  store=f"prepared/{dataset}/{s}.zarr"))
        return cells
    if name == "table2":
        return [model_cell(t["run"], o.adapt_id, "kitti_odometry", s, iterations=o.iterations,
                           selective=o.selective, frames=o.snippet_length)
                for _, o in table2_variants() for s in t["sequences"]]
    seqs = [("vkitti2", f"Scene{sc}_{c}", {"scene": sc, "condition": c})
            for sc in (VK2["scenes"] if VK2 else []) for c in VK2["conditions"]]
    for sc, where in t.get("kitti", {}).items():
        dataset, seq = where.split("/")
        seqs.append((dataset, seq, {"scene": sc, "condition": "kitti"}))
    return method_cells(t["methods"], seqs, t.get("constant_velocity", False))


def table_cells(name):
    """The cells of a configured table (dicts; copies, the cache stays untouched)."""
    return [dict(c) for c in _table_cells(name)]


def table_spec(name):
    return {"table": name, "cells": table_cells(name), "paper": TABLES.get("paper"),
            "synthetic": SYN is not None,
            "protocol": dict(EVAL)}


def table_targets():
    return [f"results/{name}.csv" for name in ("table1", "table2", "table3") if table_cells(name)]


EXTERNAL = {slug(label): folder for label, folder in TABLES.get("table1", {}).get("external", {}).items()}


# ---- figures
def trajectory_cells(dataset, sequence):
    """The table1/table3 cells on one sequence: the methods its trajectory figure draws."""
    return [c for name in ("table1", "table3") for c in table_cells(name)
            if c["dataset"] == dataset and c["sequence"] == sequence]


def trajectory_figures(tables=("table1", "table3")):
    """Top-view figures of every sequence of ``tables``."""
    seqs = {(c["dataset"], c["sequence"]) for name in tables for c in table_cells(name)}
    return [f"results/figures/trajectories/{d}/{s}.png" for d, s in sorted(seqs)]


FIG_ATT = config.get("figures", {}).get("attention")


def attention_figures():
    if not FIG_ATT or "training" not in config:
        return []
    return [f"results/figures/attention/{s}.png" for s in FIG_ATT["sequences"]]


# ---- resources: config `resources.<group>` over these defaults, and a profile's
# set-resources / set-threads over both. gpu: 1 asks a cluster for a GPU; run
# locally, the commands use CUDA when present and the CPU otherwise.
# Memory defaults fit the synthetic default (measured peak RSS: training 1.9 GB, SOA
# 1.8 GB at 128x64); Snakemake schedules local jobs within the machine's free memory,
# so oversized claims serialise them. config/kitti.yaml sets the paper-scale values.
RESOURCE_DEFAULTS = {
    "synth": {"threads": 1, "mem_mb": 1000, "runtime": 20, "gpu": 0},
    "prepare": {"threads": 1, "mem_mb": 1000, "runtime": 30, "gpu": 0},
    "orb": {"threads": 1, "mem_mb": 1000, "runtime": 30, "gpu": 0},
    "train": {"threads": 2, "mem_mb": 3000, "runtime": 120, "gpu": 1},
    "infer": {"threads": 1, "mem_mb": 2000, "runtime": 30, "gpu": 1},
    "adapt": {"threads": 1, "mem_mb": 3000, "runtime": 60, "gpu": 1},
    "evaluate": {"threads": 1, "mem_mb": 1000, "runtime": 10, "gpu": 0},
    "table": {"threads": 1, "mem_mb": 1000, "runtime": 30, "gpu": 0},
    "figures": {"threads": 1, "mem_mb": 1000, "runtime": 10, "gpu": 0},
}


def _resource_group(group):
    return {**RESOURCE_DEFAULTS[group], **config.get("resources", {}).get(group, {})}


def threads_of(group):
    return _resource_group(group)["threads"]


def resources_of(group):
    """mem_mb, runtime (minutes) and gpu of a rule group."""
    r = _resource_group(group)
    return {k: r[k] for k in ("mem_mb", "runtime", "gpu")}
