"""ORB cache: extraction, parallel jobs, store size, sample throughput, densify, random access.

    .venv/bin/python benchmarks/bench_orb.py [--frames 300] [--samples 60]

Renders 60 synthetic frames, prepares them at 832x256 and tiles them to
``--frames`` (so every job is long enough that process start-up is noise),
then measures, each against its baseline in the same run:

1. extraction per core: ``orbsfm.orb.extract.extract_sequence`` (read store,
   ORB, pack, write store) vs a bare loop of cv2 gray + detectAndCompute over
   the same frames already in memory;
2. two ``orbsfm orb`` processes on two cores vs one, beside the same for two
   bare in-memory ORB loops (what the machine itself allows);
3. store bytes per frame at the default (about 780 keypoints fit at 256 px) and
   at 1000 keypoints (scale factor 1.2, which fills all 1000);
4. training samples (3 frames, RGB + 33-channel ORB as tensors) from the cache
   vs the released code's way: ORB on each RGB image, a 36-channel map filled
   keypoint by keypoint at int(y), int(x), divided by 255;
5. densifying a batch of 4 snippets vs a stand-in training step;
6. random snippet reads: one slice call per array vs one call per frame.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")


def timed(fn, repeats: int = 3) -> float:
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return statistics.median(out)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--samples", type=int, default=60)
    args = ap.parse_args()

    import cv2
    import numpy as np
    import torch
    import zarr

    cv2.setNumThreads(1)
    torch.set_num_threads(1)
    zarr.config.set({"threading.max_workers": 1})

    from orbsfm.data.snippets import SnippetDataset
    from orbsfm.io.kitti_odometry import read_sequence
    from orbsfm.io.atomic import atomic_directory
    from orbsfm.io.store import PreparedWriter, open_prepared
    from orbsfm.orb.dense import densify
    from orbsfm.orb.extract import extract_sequence, make_detector
    from orbsfm.orb.params import OrbParams
    from orbsfm.orb.store import open_orb
    from orbsfm.prepare.stage import prepare_sequence
    from orbsfm.synth import layouts

    res: dict = {"machine": f"{platform.machine()}, {os.cpu_count()} cores", "frames": args.frames,
                 "size": "832x256", "torch": torch.__version__, "opencv": cv2.__version__}
    tmp = Path(tempfile.mkdtemp(prefix="orbsfm-bench-orb-"))
    try:
        layouts.write_kitti_odometry(tmp / "raw", "00", layouts.make_drive(5, 60))
        prepare_sequence(read_sequence(tmp / "raw", "00", 2), tmp / "p60.zarr", (832, 256), progress=False)
        base = open_prepared(tmp / "p60.zarr")
        frames60 = base.rgb[:]
        stores = []
        for name in ("a", "b"):
            path = tmp / f"{name}.zarr"
            with atomic_directory(path) as t:
                w = PreparedWriter(t, args.frames, (832, 256))
                for i in range(args.frames):
                    w.append(frames60[i % 60])
                w.finish(K=base.K, frame_ids=np.arange(args.frames), timestamps=np.arange(args.frames) * 0.1,
                         poses=None, attrs={**base.attrs, "sequence": name})
            stores.append(path)
        frames = open_prepared(stores[0]).rgb[:]
        params = OrbParams()

        # 1. extraction per core
        det = make_detector(params)
        t_bare = timed(lambda: [det.detectAndCompute(cv2.cvtColor(f, cv2.COLOR_RGB2GRAY), None) for f in frames])

        def ours():
            out = tmp / "o.zarr"
            if out.exists():
                shutil.rmtree(out)
            extract_sequence(stores[0], out, params, progress=False)
        t_ours = timed(ours)
        res["extract_bare_frames_per_s"] = round(args.frames / t_bare, 1)
        res["extract_orbsfm_frames_per_s"] = round(args.frames / t_ours, 1)
        res["extract_throughput_vs_bare"] = round(t_bare / t_ours, 3)

        # 2. two jobs on two cores
        def jobs(k: int) -> float:
            outs = [tmp / f"job{i}.zarr" for i in range(k)]
            for o in outs:
                shutil.rmtree(o, ignore_errors=True)
            t = time.perf_counter()
            procs = [subprocess.Popen([sys.executable, "-m", "orbsfm.cli.main", "-q", "orb", "--store",
                                       str(stores[i]), "--out", str(outs[i])], stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL) for i in range(k)]
            assert all(p.wait() == 0 for p in procs)
            return time.perf_counter() - t
        t1 = statistics.median([jobs(1) for _ in range(3)])
        t2 = statistics.median([jobs(2) for _ in range(3)])
        res["one_job_s"], res["two_jobs_s"] = round(t1, 2), round(t2, 2)
        res["two_job_speedup"] = round(2 * t1 / t2, 3)
        # the machine's own ceiling: the bare in-memory ORB loop, one process vs two
        np.save(tmp / "frames.npy", frames60)  # 60 frames, looped over: as many detections as a job
        bare_code = ("import sys, cv2, numpy as np; cv2.setNumThreads(1); f = np.load(sys.argv[1]); "
                     "o = cv2.ORB_create(nfeatures=1000, scaleFactor=2.0); "
                     f"[o.detectAndCompute(cv2.cvtColor(f[i % 60], cv2.COLOR_RGB2GRAY), None) for i in range({args.frames})]")

        def bare_jobs(k: int) -> float:
            t = time.perf_counter()
            procs = [subprocess.Popen([sys.executable, "-c", bare_code, str(tmp / "frames.npy")]) for _ in range(k)]
            assert all(p.wait() == 0 for p in procs)
            return time.perf_counter() - t
        b1 = statistics.median([bare_jobs(1) for _ in range(3)])
        b2 = statistics.median([bare_jobs(2) for _ in range(3)])
        res["bare_two_process_speedup"] = round(2 * b1 / b2, 3)

        # 3. store size per frame
        def size_of(p: Path) -> float:
            return sum(f.stat().st_size for f in p.rglob("*") if f.is_file()) / len(open_orb(p))
        o_default = tmp / "job0.zarr"
        res["keypoints_default"] = round(float(open_orb(o_default).count.mean()), 1)
        res["store_bytes_per_frame_default"] = round(size_of(o_default))
        o1000 = tmp / "k1000.zarr"
        extract_sequence(stores[0], o1000, OrbParams(scale_factor=1.2), progress=False)
        res["keypoints_scale_1.2"] = round(float(open_orb(o1000).count.mean()), 1)
        res["store_bytes_per_frame_1000_keypoints"] = round(size_of(o1000))
        res["dense_uint8_map_bytes"] = 33 * 256 * 832

        # 4. training samples: cache vs on the fly (the released code's way)
        ds = SnippetDataset([stores[0]], [o_default], dense=True)
        idx = np.random.default_rng(0).integers(0, len(ds), args.samples)
        t_cache = timed(lambda: [ds[int(i)] for i in idx])
        prep = open_prepared(stores[0])
        released_orb = make_detector(params)

        def released_sample(i: int):
            out = []
            for rgb in prep.rgb[i:i + 3]:
                kps, des = released_orb.detectAndCompute(rgb, None)  # RGB array handed over as is
                m = np.zeros((256, 832, 36), np.float32)
                m[:, :, :3] = rgb
                for k, kp in enumerate(kps):
                    x, y = kp.pt
                    m[int(y), int(x), 3] = 1
                    m[int(y), int(x), 4:] = des[k]
                out.append(torch.from_numpy(m / 255.0).permute(2, 0, 1))
            return torch.stack(out)
        t_fly = timed(lambda: [released_sample(int(i)) for i in idx])
        res["samples_per_s_cache"] = round(args.samples / t_cache, 1)
        res["samples_per_s_on_the_fly"] = round(args.samples / t_fly, 1)
        res["sample_speedup"] = round(t_fly / t_cache, 2)

        # 5. densify a batch of 4 snippets vs a stand-in training step
        sparse = SnippetDataset([stores[0]], [o_default])
        batch = torch.utils.data.default_collate([sparse[int(i)] for i in idx[:4]])
        flat = lambda key: batch[key].flatten(0, 1)
        t_dense = timed(lambda: densify(flat("orb_xy"), flat("orb_descriptors"), flat("orb_response"),
                                        flat("orb_count"), 256, 832), repeats=5)
        import torchvision

        net = torchvision.models.resnet18(num_classes=6)
        net.conv1 = torch.nn.Conv2d(72, 64, 7, 2, 3, bias=False)
        x = torch.randn(8, 72, 256, 832)  # 4 snippets x 2 (target, reference) pairs

        def step():
            net.zero_grad()
            net(x).sum().backward()
        t_step = timed(step, repeats=2)
        res["densify_batch4_ms"] = round(t_dense * 1e3, 1)
        res["standin_step_ms"] = round(t_step * 1e3, 1)
        res["densify_over_standin_step"] = round(t_dense / t_step, 4)

        # 6. random access
        o = open_orb(o_default)
        starts = np.random.default_rng(1).integers(0, len(o) - 3, 100)
        t_slice = timed(lambda: [(prep.rgb[s:s + 3], o.records[s:s + 3]) for s in starts])
        t_frames = timed(lambda: [[(prep.rgb[s + j], o.records[s + j]) for j in range(3)] for s in starts])
        t_call = timed(lambda: [o.records[s] for s in starts])
        res["snippet_read_ms_slices"] = round(t_slice / 100 * 1e3, 2)
        res["snippet_read_ms_per_frame_calls"] = round(t_frames / 100 * 1e3, 2)
        res["orb_frame_read_call_ms"] = round(t_call / 100 * 1e3, 3)
        print(json.dumps(res, indent=2))
    finally:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
