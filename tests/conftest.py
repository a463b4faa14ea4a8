"""Shared fixtures: a tiny synthetic world in all three native layouts."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
TINY_FRAMES = 4


def reference_dir() -> Path | None:
    """``ORBSFM_REFERENCE_DIR`` (real KITTI files), or None when unset or missing."""
    value = os.environ.get("ORBSFM_REFERENCE_DIR")
    if value and Path(value).is_dir():
        return Path(value)
    return None


@pytest.fixture(scope="module")
def one_torch_thread():
    """Small tensors on 2 shared cores: OpenMP threads spin against each other (30x slower measured)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def reference() -> Path:
    ref = reference_dir()
    if ref is None:
        pytest.skip("real KITTI reference files not available: set ORBSFM_REFERENCE_DIR to shared/reference")
    return ref


@pytest.fixture(scope="session")
def tiny_trees(tmp_path_factory) -> dict[str, Path]:
    """Render 4 frames of each layout at KITTI's native size (about 10 s)."""
    from orbsfm.synth import layouts

    root = tmp_path_factory.mktemp("synthetic")
    raw = root / "kitti_raw"
    layouts.write_kitti_raw_calib(raw / "2011_09_26")
    layouts.write_kitti_raw_drive(raw / "2011_09_26" / "2011_09_26_drive_0001_sync",
                                  layouts.make_drive(11, TINY_FRAMES))
    layouts.write_kitti_odometry(root / "kitti_odometry", "00", layouts.make_drive(12, TINY_FRAMES))
    layouts.write_vkitti2_scene(root / "vkitti2" / "Scene01", layouts.make_drive(13, TINY_FRAMES, stops=False),
                                ["clone", "fog"])
    return {"root": root, "kitti_raw": raw, "kitti_odometry": root / "kitti_odometry", "vkitti2": root / "vkitti2"}


def make_stores(trees: dict[str, Path], root: Path, size: tuple[int, int], orb_params=None):
    """Prepared + ORB stores of the tiny odometry 00 and vKITTI2 Scene01/clone sequences."""
    from orbsfm.io import kitti_odometry, vkitti2
    from orbsfm.orb.extract import extract_sequence
    from orbsfm.orb.params import OrbParams
    from orbsfm.prepare.stage import prepare_sequence

    prep, orb = [], []
    for name, src in (("00", kitti_odometry.read_sequence(trees["kitti_odometry"], "00", 2)),
                      ("Scene01_clone", vkitti2.read_scene(trees["vkitti2"], "01", "clone"))):
        p, o = root / f"{name}.zarr", root / f"{name}_orb.zarr"
        prepare_sequence(src, p, size, progress=False)
        extract_sequence(p, o, orb_params or OrbParams(), progress=False)
        prep.append(p)
        orb.append(o)
    return prep, orb


def session_dir(tmp_path_factory) -> Path:
    """A folder common to every pytest-xdist worker of this session (and to this session only):
    the parent of a worker's base temporary folder, or the base folder itself without xdist."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@pytest.fixture(scope="session")
def learning_stores(tmp_path_factory):
    """The learning tests' stores (the default's training drives and three unseen routes), rendered
    once for the whole session: the pytest-xdist workers share them through a file lock, so the
    learning files run on both workers and only the first renders (about 2 minutes)."""
    import json

    import yaml
    from filelock import FileLock

    from orbsfm.experiments.learning import TEST_ROUTE_SEEDS, Stores, build_stores

    shared = session_dir(tmp_path_factory)
    root, done = shared / "learning_stores", shared / "learning_stores.json"
    with FileLock(str(shared / "learning_stores.lock")):
        if not done.exists():
            config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
            stores = build_stores(root, config, TEST_ROUTE_SEEDS, base_dir=REPO)  # never tuned on
            done.write_text(json.dumps({"train": [str(p) for p in stores.train],
                                        "train_orb": [str(p) for p in stores.train_orb],
                                        "routes": [[n, str(p), str(o)] for n, p, o in stores.routes]}))
    d = json.loads(done.read_text())
    return Stores([Path(p) for p in d["train"]], [Path(p) for p in d["train_orb"]],
                  [(n, Path(p), Path(o)) for n, p, o in d["routes"]])


@pytest.fixture(scope="session")
def tiny_dag(tmp_path_factory) -> dict[str, Path]:
    """The workflow's test world run end to end once a session (tests/tiny_dag.py, about 2 minutes):
    ``workdir``, the run's folder, which tests/test_workflow.py edits and reruns, and
    ``reference``, a copy of its outputs taken before any test ran, which tests/test_slurm.py
    compares the SLURM executor's with. The workers share it through a file lock."""
    from filelock import FileLock

    import tiny_dag

    shared = session_dir(tmp_path_factory)
    out = {"workdir": shared / "tiny_dag", "reference": shared / "tiny_dag_reference"}
    with FileLock(str(shared / "tiny_dag.lock")):
        done = shared / "tiny_dag.done"
        if not done.exists():
            tiny_dag.build(out["workdir"], out["reference"])
            done.touch()
    return out


@pytest.fixture(scope="module")
def good(tiny_trees, tmp_path_factory):
    """Good inputs for every command: the tiny trees, stores of odometry 00 at 128x64, a one-step
    attention run (ResNet-18 depth encoder), its ground truth and a constant-velocity guess."""
    import json

    import yaml

    from orbsfm.cli.main import main
    from orbsfm.io import kitti_odometry
    from orbsfm.orb.extract import extract_sequence
    from orbsfm.orb.params import OrbParams
    from orbsfm.prepare.stage import prepare_sequence

    root = tmp_path_factory.mktemp("good")
    prep, orb = root / "prepared" / "00.zarr", root / "orb" / "00.zarr"
    prepare_sequence(kitti_odometry.read_sequence(tiny_trees["kitti_odometry"], "00", 2), prep, (128, 64),
                     progress=False)
    extract_sequence(prep, orb, OrbParams(nlevels=3, edge_threshold=8, patch_size=15), progress=False)
    manifest = root / "manifest.json"
    manifest.write_text(json.dumps({"train": ["00"], "val": []}))
    options = json.dumps({"posenet": "attention", "depth_encoder": 18, "depth_width": 0.25, "pose_width": 0.25, "iterations": 1,
                          "batch_size": 1, "checkpoint_every": 1, "val_every": 10**6})
    train = ["train", "--manifest", str(manifest), "--prepared-dir", str(prep.parent), "--orb-dir", str(orb.parent),
             "--options", options, "--out", str(root / "run"), "--threads", "1"]
    assert main(["-q", *train]) == 0
    gt = root / "gt.txt"
    assert main(["-q", "export-poses", "--store", str(prep), "--out", str(gt)]) == 0
    pred = root / "pred.txt"
    assert main(["-q", "constant-velocity", "--store", str(prep), "--out", str(pred)]) == 0
    config = root / "config.yaml"
    config.write_text(yaml.safe_dump(yaml.safe_load((REPO / ".test" / "config" / "config.yaml").read_text())))
    static = root / "static_frames.txt"
    static.write_text("2011_09_26 2011_09_26_drive_0001 0000000001\n")
    return {"root": root, "trees": tiny_trees, "prep": prep, "orb": orb, "manifest": manifest, "train": train,
            "checkpoint": root / "run" / "checkpoint_best.pt", "gt": gt, "pred": pred, "config": config,
            "static": static}


def _pid_alive(lock: Path) -> bool:
    try:
        os.kill(int(lock.read_text()), 0)
    except (OSError, ValueError):  # no such process, or an unreadable lock
        return False
    return True


@pytest.hookimpl(tryfirst=True)
def pytest_sessionstart(session):
    """Before the first test (on the controller only): remove what earlier sessions left in the
    temporary root, and say how much room this one has.

    pyproject keeps only a failed session's folders, and pytest frees earlier ones only at a
    session's end, so a full /tmp would fail the run before its end could free it (CI at 7639b31:
    the last 16 % of the tests "no space left on the device"; a session here writes about 3 GB).
    A folder whose ``.lock`` names a live process belongs to a session still running and stays."""
    import shutil

    if os.environ.get("PYTEST_XDIST_WORKER") or session.config.option.basetemp:
        return
    base = session.config._tmp_path_factory.getbasetemp()
    freed = 0
    for old in base.parent.glob("pytest-[0-9]*"):
        if old == base or old.is_symlink() or _pid_alive(old / ".lock"):
            continue
        freed += sum(f.stat().st_size for f in old.rglob("*") if f.is_file() and not f.is_symlink())
        shutil.rmtree(old, ignore_errors=True)
    free = shutil.disk_usage(base).free
    line = f"temporary folders in {base}: {free / 2**30:.1f} GiB free"
    if freed:
        line += f" after removing {freed / 2**30:.1f} GiB that earlier sessions left"
    if free < 4 << 30:
        line += "; WARNING: the suite writes about 3 GB, tests may fail with a full disk"
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None:
        reporter.write_line(line)


def pytest_collection_modifyitems(session, config, items):
    """The files in the order pytest-xdist's loadfile hands them out (with --no-loadscope-reorder,
    as `make test` runs it, on 3 workers): attention's learning run (the longest; its worker
    renders the learning stores), the SLURM file (which mostly waits on the cluster's scheduling)
    and the end-to-end workflow, one a worker, from the start; then the concat and baseline runs
    on the first two workers free; then the largest of the rest.

    A worker is sent another file whenever two or fewer of its tests are left, one file at a
    time, so a file of a single test is always sent with the next one: each learning run is
    followed by a short file of several tests (test_geometry, test_splits, test_error_budget),
    that keeps its worker from taking the next long one too (at 1b44e74, without them, the
    workflow's worker ran concat and then baseline, to the end)."""
    first = ("test_learning_attention.py", "test_slurm.py", "test_workflow.py", "test_geometry.py")
    then = ("test_learning_concat.py", "test_splits.py", "test_learning_baseline.py", "test_error_budget.py",
            "test_adapt.py", "test_trainer.py", "test_synth_effects.py", "test_faults.py", "test_models.py",
            "test_bad_input.py", "test_layouts.py", "test_cli_errors.py")
    rank = {name: i for i, name in enumerate(first + then)}
    items.sort(key=lambda item: rank.get(Path(str(item.fspath)).name, len(rank)))


class SmallDisk:
    """A small tmpfs of its own (root only): a file system that can be filled up."""

    LARGEST = 1 << 30  # fill() refuses a file system larger than this: never the machine's own disk

    def __init__(self, mount: Path) -> None:
        self.mount = mount
        self.filler = mount / "filler"

    def free(self) -> int:
        st = os.statvfs(self.mount)
        return st.f_bavail * st.f_frsize

    def fill(self, leave: int = 0) -> None:
        """Take all but ``leave`` bytes (rounded down to whole pages)."""
        st = os.statvfs(self.mount)
        if st.f_blocks * st.f_frsize > self.LARGEST:
            raise RuntimeError(f"{self.mount} is on a {st.f_blocks * st.f_frsize / 2**30:.1f} GiB file system, "
                               "not the small tmpfs: refusing to fill it")
        self.filler.unlink(missing_ok=True)
        take = max(0, self.free() - leave)
        with open(self.filler, "wb") as f:
            while take > 0:
                n = min(take, 1 << 20)
                try:
                    f.write(b"\0" * n)
                    f.flush()
                except OSError:
                    break
                take -= n

    def empty(self) -> None:
        self.filler.unlink(missing_ok=True)


@contextlib.contextmanager
def mounted(target: Path, *options: str, source: str = "tmpfs", fstype: str | None = "tmpfs"):
    """``mount`` ``source`` on ``target`` for the block, unmounted after it; a test that needs
    it skips, saying why, where this user cannot mount (not root, or a container that forbids it)."""
    import subprocess

    if os.geteuid() != 0:
        pytest.skip("mounting a file system needs root (the project's CI runs as root)")
    cmd = ["mount", *(["-t", fstype] if fstype else []), *options, source, str(target)]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        pytest.skip(f"cannot mount here ({' '.join(cmd)}: {res.stderr.strip()})")
    if target.stat().st_dev == target.parent.stat().st_dev:  # a mount that did not take: still the parent's disk
        subprocess.run(["umount", "-l", str(target)], capture_output=True)
        pytest.skip(f"{' '.join(cmd)} succeeded, yet {target} is still on its parent's file system")
    try:
        yield target
    finally:
        subprocess.run(["umount", "-l", str(target)], capture_output=True)


@pytest.fixture
def small_disk(tmp_path):
    """A 256 MiB tmpfs at ``tmp_path/disk`` (memory only while filled), unmounted after the test."""
    target = tmp_path / "disk"
    target.mkdir()
    with mounted(target, "-o", "size=256m"):
        yield SmallDisk(target)


def flip_keeping_stat(path: Path, at: float = 0.5, count: int = 16):
    """Invert ``count`` bytes of ``path`` from ``at`` (a fraction of its length), keeping its size
    and modification time, as a failing disk or a bad copy would (even a protected file); return
    an undo that restores the bytes, mode and times."""
    st, data = path.stat(), path.read_bytes()
    i = min(int(len(data) * at), max(0, len(data) - count))
    damaged = data[:i] + bytes(b ^ 0xFF for b in data[i:i + count]) + data[i + count:]
    path.chmod(st.st_mode | 0o200)
    path.write_bytes(damaged)
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert path.stat().st_size == st.st_size and path.stat().st_mtime_ns == st.st_mtime_ns

    def undo():
        path.write_bytes(data)
        path.chmod(st.st_mode)
        os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    return undo


def first_chunk(store: Path, array: str) -> Path:
    """The chunk file of ``array`` in zarr ``store`` that holds its first frames (``c/0/...``)."""
    return sorted(p for p in (store / array / "c").rglob("*") if p.is_file())[0]


@contextlib.contextmanager
def read_only(folder: Path):
    """``folder`` read-only for the block, as a shared dataset copy is: a read-only bind mount
    where root may mount (root ignores permission bits), else the write bits off (restored
    after). Yields whether writes are refused (False: root in a container that forbids mounts)."""
    import subprocess

    if os.geteuid() == 0:
        res = subprocess.run(["mount", "--bind", "-o", "ro", str(folder), str(folder)], capture_output=True)
        if res.returncode != 0:
            yield False
            return
        try:
            yield True
        finally:
            subprocess.run(["umount", "-l", str(folder)], capture_output=True)
        return
    modes = {p: p.stat().st_mode for p in [folder, *folder.rglob("*")]}
    for p, mode in modes.items():
        p.chmod(mode & ~0o222)
    try:
        yield True
    finally:
        for p, mode in modes.items():
            p.chmod(mode)
