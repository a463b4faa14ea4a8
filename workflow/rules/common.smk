# Shared helpers: config validation, sequence lists, paths (included first).
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(workflow.basedir)))  # the orbsfm package beside this Snakefile

from orbsfm.config import validate_config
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


def run_options(run):
    """JSON options of one training run: defaults updated by the run's own entry."""
    import json

    opts = {**config["training"]["defaults"], **config["training"]["runs"][run]}
    return json.dumps(opts, sort_keys=True)


def kitti_raw_training_stores(kind):
    """Prepared or ORB stores of every train and val drive (the manifest's inputs)."""
    root = "prepared" if kind == "prepared" else f"orb/{ORB_ID}"
    return expand(f"{root}/kitti_raw/{{drive}}_{{camera}}.zarr", drive=kitti_raw_train_drives(), camera=RAW["cameras"])


# ---- test time: which sequences, which SOA settings
def soa_settings():
    """{adapt_id: options mapping} of the configured SOA settings."""
    from orbsfm.adapt.soa import SoaOptions

    return {SoaOptions.from_mapping(v).adapt_id: v for v in config.get("adaptation", {}).values()}


ADAPT = soa_settings()


def test_sequences():
    """(dataset, sequence) of every test sequence: odometry sequences and vKITTI2 scene/conditions."""
    out = []
    if ODO is not None:
        out += [("kitti_odometry", s) for s in ODO["sequences"]]
    if VK2 is not None:
        out += [("vkitti2", f"Scene{s}_{c}") for s in VK2["scenes"] for c in VK2["conditions"]]
    return out


def run_uses_orb(run):
    from orbsfm.train.options import RunOptions

    return RunOptions.from_mapping(json.loads(run_options(run))).uses_orb


def metric_files():
    """metrics/{run}/{adapt_id}/{dataset}/{sequence}.json for every run, setting and test sequence."""
    if "training" not in config or RAW is None:
        return []
    return [
        f"metrics/{run}/{adapt}/{dataset}/{seq}.json"
        for run in config["training"]["runs"]
        for adapt in ["none", *ADAPT]
        for dataset, seq in test_sequences()
    ]


def test_orb_input(w):
    """The test sequence's ORB store, for runs whose PoseNet reads ORB."""
    return [f"orb/{ORB_ID}/{w.dataset}/{w.sequence}.zarr"] if run_uses_orb(w.run) else []


def test_orb_arg(w, input):
    return f"--orb {input.orb}" if input.orb else ""


def ground_truth_file(w):
    """The odometry download's poses/NN.txt (what the paper's evaluator reads), else a store's poses."""
    if w.dataset == "kitti_odometry":
        return f"{ODO['root']}/poses/{w.sequence}.txt"
    return f"groundtruth/{w.dataset}/{w.sequence}.txt"
