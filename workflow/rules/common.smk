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

from orbsfm.config import imported_networks, seed_runs, training_runs, validate_config
from orbsfm.protocol import protocol as evaluation_protocol
from orbsfm.tables.spec import ground_truth_path, slug, soa_settings, table_config, table_specs
from orbsfm.orb.params import OrbParams, orb_id
from orbsfm.provenance.sources import stage_sources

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
    """The package files a stage runs (see orbsfm/provenance/sources.py), as paths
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
# model folder -> options: every training run once per seed of training.seeds (models/{run}-seed{n}/)
TRAINING_RUNS = training_runs(config.get("training"))


def run_options(run):
    """JSON options of one model folder: defaults updated by the run's entry and its seed (imported: its PoseNet)."""
    if run in IMPORTED:
        return json.dumps(imported_networks(IMPORTED[run]))
    return json.dumps(TRAINING_RUNS[run], sort_keys=True)


def kitti_raw_training_stores(kind):
    """Prepared or ORB stores of every train and val drive (the manifest's inputs)."""
    root = "prepared" if kind == "prepared" else f"orb/{ORB_ID}"
    return expand(f"{root}/kitti_raw/{{drive}}_{{camera}}.zarr", drive=kitti_raw_train_drives(), camera=RAW["cameras"])


# ---- test time: which sequences, which SOA settings
EVAL = evaluation_protocol(config.get("evaluation"))  # align, precision, segment_lengths
# a prepared store -> a KITTI pose file (`orbsfm export-poses` / `constant-velocity`)
STORE_POSES_INPUT = dict(store="prepared/{dataset}/{sequence}.zarr", src=sources("orbsfm.cli.inspect"))
RUNS = [*TRAINING_RUNS, *IMPORTED]
TABLES = config.get("tables", {})


# the tables' model (orbsfm.tables.spec): cells, the SOA settings they name, every file they read
TABLE_CONFIG = table_config(config)
TABLE_SPECS = table_specs(TABLE_CONFIG)
ADAPT = soa_settings(TABLE_CONFIG)  # adapt_id -> SOA options mapping (named settings and Table II's variants)


@lru_cache(maxsize=None)
def run_uses_orb(run):
    from orbsfm.train.options import RunOptions

    return RunOptions.from_mapping(json.loads(run_options(run))).uses_orb


def test_orb_input(w):
    """The test sequence's ORB store, for runs whose PoseNet reads ORB."""
    return [f"orb/{ORB_ID}/{w.dataset}/{w.sequence}.zarr"] if run_uses_orb(w.run) else []


def test_orb_arg(w, input):
    return f"--orb {input.orb}" if input.orb else ""


def ground_truth_file(w):
    return ground_truth_path(TABLE_CONFIG, w.dataset, w.sequence)


def table_cells(name):
    """The cells of a configured table (copies: the specification stays untouched)."""
    return [dict(c) for c in TABLE_SPECS[name].cells] if name in TABLE_SPECS else []


def table_targets():
    return [f"results/{name}.csv" for name in ("table1", "table2", "table3") if table_cells(name)]


EXTERNAL = {slug(label): folder for label, folder in TABLES.get("table1", {}).get("external", {}).items()}


# ---- figures
def trajectory_cells(dataset, sequence):
    """The table1/table3 cells on one sequence: the methods its trajectory figure draws (each
    method's first seed: the figure stays readable; the tables give the spread)."""
    return [c for name in ("table1", "table3") for c in table_cells(name)
            if c["dataset"] == dataset and c["sequence"] == sequence and c.get("seed_index", 0) == 0]


def trajectory_figures(tables=("table1", "table3")):
    """Top-view figures of every sequence of ``tables``."""
    seqs = {(c["dataset"], c["sequence"]) for name in tables for c in table_cells(name)}
    return [f"results/figures/trajectories/{d}/{s}.png" for d, s in sorted(seqs)]


FIG_ATT = config.get("figures", {}).get("attention")
# the attention figure draws the run's first seed
FIG_ATT_RUN = seed_runs(config.get("training"), FIG_ATT["run"])[0][0] if FIG_ATT else None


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
