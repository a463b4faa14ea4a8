"""``orbsfm`` entry point. Parsing only; each stage's module is imported when
its command runs, so ``orbsfm --help`` stays instant."""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from typing import Sequence

from orbsfm.config import RELEASED_NETWORKS
from orbsfm.protocol import ALIGNMENTS, DEVKIT_LENGTHS_M, PAPER_ALIGNMENT, PRECISIONS


def size_arg(text: str) -> tuple[int, int]:
    """``832x256`` -> (832, 256)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 832x256, got {text!r}") from None
    if w <= 0 or h <= 0:
        raise argparse.ArgumentTypeError(f"size must be positive, got {text!r}")
    return w, h


def _synth(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("synth", help="render the synthetic world in a native dataset layout")
    layouts = p.add_subparsers(dest="layout", required=True)

    c = layouts.add_parser("kitti-raw-calib", help="per-date KITTI-raw calibration files")
    c.add_argument("--out", required=True, help="the {root}/{date} folder")
    c.add_argument("--size", type=size_arg, default=(1242, 375))

    d = layouts.add_parser("kitti-raw-drive", help="one {date}_drive_NNNN_sync folder")
    d.add_argument("--out", required=True, help="the drive folder to write")
    d.add_argument("--cameras", type=int, nargs="+", default=[2, 3])

    o = layouts.add_parser("kitti-odometry", help="sequences/NN and poses/NN.txt")
    o.add_argument("--root", required=True)
    o.add_argument("--sequence", required=True)
    o.add_argument("--camera", type=int, default=2)

    v = layouts.add_parser("vkitti2", help="one SceneNN folder under several conditions")
    v.add_argument("--out", required=True, help="the SceneNN folder to write")
    v.add_argument("--conditions", nargs="+", required=True)

    a = layouts.add_parser("all", help="everything a config's `synthetic` section asks for")
    a.add_argument("--config", required=True)
    for q in (d, o, v):
        q.add_argument("--seed", type=int, required=True, help="world and route seed")
        q.add_argument("--frames", type=int, required=True)
        q.add_argument("--size", type=size_arg, default=(1242, 375))
        q.add_argument("--effects", default="{}",
                       help="JSON of synthetic.effects (orbsfm/synth/effects.py; every knob 0: off)")
    p.set_defaults(module="orbsfm.cli.synth")


def _prepare(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("prepare", help="native sequence -> prepared/{dataset}/{sequence}.zarr")
    kinds = p.add_subparsers(dest="dataset", required=True)
    r = kinds.add_parser("kitti-raw", help="one drive and camera")
    r.add_argument("--root", required=True)
    r.add_argument("--drive", required=True, help="e.g. 2011_09_26_drive_0001")
    r.add_argument("--camera", required=True, help="02 or 03")
    rule = r.add_mutually_exclusive_group(required=True)
    rule.add_argument("--min-speed", type=float, help="OXTS speed rule threshold, m/s")
    rule.add_argument("--static-frames", help="static-frame list (date drive frame)")
    o = kinds.add_parser("kitti-odometry", help="one odometry sequence")
    o.add_argument("--root", required=True)
    o.add_argument("--sequence", required=True)
    o.add_argument("--camera", type=int, default=2)
    v = kinds.add_parser("vkitti2", help="one scene under one condition")
    v.add_argument("--root", required=True)
    v.add_argument("--scene", required=True, help="two digits, e.g. 01")
    v.add_argument("--condition", required=True)
    v.add_argument("--camera", type=int, default=0)
    for q in (r, o, v):
        q.add_argument("--size", type=size_arg, required=True, help="stored WIDTHxHEIGHT, e.g. 832x256")
        q.add_argument("--interpolation", choices=["area", "linear", "cubic"], default="area")
        q.add_argument("--compression", choices=["none", "lz4", "zstd"], default="none",
                       help="codec of the frame chunks (none: fastest to write and read)")
        q.add_argument("--out", required=True, help="the .zarr store to write")
    p.set_defaults(module="orbsfm.cli.prepare")


def _manifest(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("manifest", help="KITTI-raw train/val split by drive, as JSON")
    p.add_argument("--stores", nargs="+", required=True, help="prepared KITTI-raw stores")
    p.add_argument("--drives", nargs="+", required=True, help="every drive of the download, test drives included")
    p.add_argument("--cameras", nargs="+", required=True)
    p.add_argument("--test-scenes", required=True)
    p.add_argument("--val-fraction", type=float, required=True)
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--mapping", required=True, help="odometry-to-raw mapping (YAML)")
    p.add_argument("--out", required=True)
    p.set_defaults(module="orbsfm.cli.prepare", command="manifest")


def _orb(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("orb", help="prepared store -> sparse ORB store (orb/{orb_id}/{dataset}/{sequence}.zarr)")
    p.add_argument("--store", required=True, help="the prepared .zarr store")
    p.add_argument("--out", required=True, help="the ORB .zarr store to write")
    p.add_argument("--orb-id", help="refuse to run unless the parameters hash to this id")
    p.add_argument("--threads", type=int, default=1, help="OpenCV threads (1 per Snakemake job)")
    g = p.add_argument_group("ORB parameters (defaults: the paper)")
    g.add_argument("--nfeatures", type=int, default=1000)
    g.add_argument("--scale-factor", type=float, default=2.0)
    g.add_argument("--nlevels", type=int, default=8)
    g.add_argument("--edge-threshold", type=int, default=31)
    g.add_argument("--first-level", type=int, default=0)
    g.add_argument("--wta-k", type=int, default=2)
    g.add_argument("--score-type", choices=["harris", "fast"], default="harris")
    g.add_argument("--patch-size", type=int, default=31)
    g.add_argument("--fast-threshold", type=int, default=20)
    g.add_argument("--gray", choices=["rgb", "bgr"], default="rgb",
                   help="rgb: true luma; bgr: the released code's RGB-fed-as-BGR conversion")
    p.set_defaults(module="orbsfm.cli.orb")


def _train(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train DepthNet + a PoseNet from the stores (models/{run})")
    p.add_argument("--manifest", required=True, help="prepared/kitti_raw/manifest.json")
    p.add_argument("--prepared-dir", required=True, help="folder of the prepared KITTI-raw stores")
    p.add_argument("--orb-dir", required=True, help="folder of their ORB stores (orb/{orb_id}/kitti_raw)")
    p.add_argument("--options", required=True, help="the run's options as JSON (see orbsfm.train.options)")
    p.add_argument("--out", required=True, help="models/{run}: final checkpoints; work state in {out}/train")
    p.add_argument("--device", default=None, help="cuda or cpu (default: cuda when present)")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    p.set_defaults(module="orbsfm.cli.train")


def _infer(sub: argparse._SubParsersAction) -> None:
    for name, text in (("infer", "trained run -> trajectory of one test sequence (KITTI pose file + HDF5 record)"),
                       ("adapt", "the same with selective online adaptation (paper Algorithm 1)")):
        p = sub.add_parser(name, help=text)
        p.add_argument("--checkpoint", required=True, help="models/{run}/checkpoint_best.pt (only read)")
        p.add_argument("--store", required=True, help="prepared store of the test sequence")
        p.add_argument("--orb", help="its ORB store (needed by the concat and attention PoseNets)")
        p.add_argument("--out", required=True, help="KITTI pose file to write")
        p.add_argument("--record", help="HDF5 record of per-frame outputs to write")
        p.add_argument("--device", default=None, help="cuda or cpu (default: cuda when present)")
        p.add_argument("--threads", type=int, default=None, help="torch CPU threads")
        if name == "infer":
            p.add_argument("--batch-size", type=int, default=16)
        else:
            p.add_argument("--options", required=True, help="SOA options as JSON (see orbsfm.adapt.soa.SoaOptions)")
            p.add_argument("--adapted-checkpoint", help="where to write the adapted weights")
        p.set_defaults(module="orbsfm.cli.infer")


def _evaluate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("evaluate", help="ATE, KITTI segment errors and RPE of a KITTI pose file")
    p.add_argument("--gt", required=True, help="ground-truth KITTI pose file (12 columns)")
    p.add_argument("--pred", required=True, help="prediction: 12 columns, or 13 with the frame index first")
    p.add_argument("--align", choices=ALIGNMENTS, default=PAPER_ALIGNMENT,
                   help="alignment of the prediction to the ground truth (paper: 7dof)")
    p.add_argument("--precision", choices=PRECISIONS, default=PRECISIONS[0],
                   help="double: kitti-odom-eval's arithmetic (the paper's numbers); devkit: the official "
                        "C++ devkit's 32-bit floats, row for row")
    p.add_argument("--lengths", type=float, nargs="+", default=list(DEVKIT_LENGTHS_M), metavar="M",
                   help="segment lengths in m (default: the devkit's 100 200 ... 800)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--out", help="also write the JSON object to this file")
    p.add_argument("--segments", help="write the per-segment rows here, in the devkit's errors/NN.txt format")
    p.add_argument("--store", help="the sequence's prepared store: with a dynamic mask (synthetic traffic), the RPE "
                                   "is also split between pairs with and without moving vehicles")
    p.add_argument("--allow-missing", action="store_true",
                   help="accept a 12-column prediction with fewer lines than the ground truth (frames 0..M-1)")
    p.set_defaults(module="orbsfm.cli.evaluate")


def _info(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="summarise prepared stores")
    p.add_argument("stores", nargs="+")
    p.set_defaults(module="orbsfm.cli.inspect", command="info")
    e = sub.add_parser("export-poses", help="a prepared store's ground-truth poses as a KITTI pose file")
    e.add_argument("--store", required=True)
    e.add_argument("--out", required=True)
    e.set_defaults(module="orbsfm.cli.inspect", command="export-poses")
    g = sub.add_parser("constant-velocity", help="the straight-line constant-velocity guess for a store's frames")
    g.add_argument("--store", required=True)
    g.add_argument("--out", required=True)
    g.set_defaults(module="orbsfm.cli.inspect", command="constant-velocity")
    c = sub.add_parser("check-config", help="validate a config file against the workflow schema")
    c.add_argument("config")
    c.set_defaults(module="orbsfm.cli.inspect", command="check-config")


def _tables(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("table", help="metric files -> results/tableN.csv, .md (paper layout) and .provenance.json")
    p.add_argument("--config", required=True,
                   help="the config's table sections as JSON (orbsfm.tables.spec.table_config; the workflow passes them)")
    p.add_argument("--table", required=True, choices=["table1", "table2", "table3"])
    p.add_argument("--out", required=True, help="results/tableN.csv; the .md and .provenance.json go beside it")
    p.add_argument("--rehash", action="store_true",
                   help="hash every artifact's bytes, ignoring the digest sidecars (orbsfm audit always does)")
    p.set_defaults(module="orbsfm.cli.tables")
    a = sub.add_parser("audit", help="re-hash a table's provenance chain; exit 1 naming the first changed artifact")
    a.add_argument("table", help="results/tableN.csv (its .provenance.json is read)")
    a.add_argument("--quiet-tree", action="store_true", help="print only the verdict, not the tree")
    a.set_defaults(module="orbsfm.cli.tables")


def _released(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("import-checkpoint", help="the authors' released PoseNet + DispNet weights -> models/{run}/")
    p.add_argument("--pose", required=True, help="released exp_pose_*.pth.tar")
    p.add_argument("--disp", required=True, help="released dispnet_*.pth.tar")
    p.add_argument("--posenet", choices=["baseline", "concat", "attention"], default=RELEASED_NETWORKS["posenet"])
    p.add_argument("--depth-encoder", type=int, choices=[18, 50], default=RELEASED_NETWORKS["depth_encoder"])
    p.add_argument("--out", required=True, help="models/{run}: checkpoint_best.pt, checkpoint_latest.pt, config.yaml")
    p.set_defaults(module="orbsfm.cli.released")


def _figures(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plot-trajectories", help="top view of ground truth and predictions, aligned as evaluated (Fig. 6)")
    p.add_argument("--gt", required=True, help="ground-truth KITTI pose file")
    p.add_argument("--pred", nargs="+", required=True, metavar="LABEL=PATH", help="predicted KITTI pose files")
    p.add_argument("--align", choices=ALIGNMENTS, default=PAPER_ALIGNMENT)
    p.add_argument("--title", default="")
    p.add_argument("--out", required=True, help="PNG to write")
    p.set_defaults(module="orbsfm.cli.figures", command="plot-trajectories")
    a = sub.add_parser("plot-attention", help="attention overlays on frames n, and n paired with n+k (Figs. 4, 5)")
    a.add_argument("--checkpoint", required=True, help="checkpoint of an attention PoseNet run")
    a.add_argument("--store", required=True, help="prepared store of the sequence")
    a.add_argument("--orb", required=True, help="its ORB store")
    a.add_argument("--frames", type=int, nargs="+", required=True, help="frames n of the overlays")
    a.add_argument("--intervals", type=int, nargs="+", required=True, help="gaps k of the frame-interval study")
    a.add_argument("--title", default="")
    a.add_argument("--threads", type=int, default=None)
    a.add_argument("--out", required=True, help="PNG to write")
    a.set_defaults(module="orbsfm.cli.figures", command="plot-attention")


def build_parser() -> argparse.ArgumentParser:
    from orbsfm import __version__

    parser = argparse.ArgumentParser(prog="orbsfm", description="ORB-SfMLearner pipeline stages (each Snakemake rule runs one).")
    parser.add_argument("--version", action="version", version=f"orbsfm {__version__}")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (_synth, _prepare, _manifest, _orb, _train, _infer, _evaluate, _info, _tables, _figures, _released):
        add(sub)
    return parser


def _terminated(signum: int, frame) -> None:
    """SIGTERM (scancel, a preempted job, Snakemake stopping) as an exception: the atomic
    writers then remove their temporaries, and the exit status is the shell's 128 + 15."""
    raise SystemExit(128 + signum)


def main(argv: Sequence[str] | None = None) -> int:
    import signal

    args = build_parser().parse_args(argv)
    from orbsfm.errors import OrbsfmError

    if argv is None:  # run as a program: start again under tcmalloc where it is installed
        from orbsfm.cli.allocator import restart_under_allocator

        try:
            restart_under_allocator()
        except OrbsfmError as e:
            return _fail(args.command, str(e))
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    if _in_main_thread():
        signal.signal(signal.SIGTERM, _terminated)

    try:
        return int(importlib.import_module(args.module).run(args) or 0)
    except OrbsfmError as e:
        return _fail(args.command, str(e))
    except OSError as e:  # a library's file error: one line with the path that caused it
        if e.filename is None:
            raise
        where = f"{e.filename} -> {e.filename2}" if e.filename2 else e.filename
        return _fail(args.command, f"{where}: {e.strerror or e}")


def _in_main_thread() -> bool:
    """Whether this is the main thread (the only one that may set a signal handler)."""
    import threading

    return threading.current_thread() is threading.main_thread()


def _fail(command: str, message: str) -> int:
    """Print one line (a multi-line message folded) and return the exit status 2."""
    print(f"orbsfm {command}: error: " + " ".join(message.split()), file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
