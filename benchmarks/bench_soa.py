"""Time one SOA snippet (paper defaults: 3 frames, k = 2 Adam steps, 3 passes) at a given size.

    .venv/bin/python benchmarks/bench_soa.py [--size 832x256] [--depth 50] [--posenet attention]
        [--threads 1] [--snippets 3]

Random weights and random frames (with ~600 ORB keypoints a frame) of the
given size: the cost of SOA does not depend on what the pixels show. Each
snippet runs what ``orbsfm.adapt.soa.adapt_sequence`` runs for one pair: a
fresh Adam (reset_optimizer, as released), then pass / step / pass / step /
pass, keeping a copy of the weights at each better pass. Prints seconds a
snippet (the first one, a warm-up, is reported apart) and the parameter count.
"""

from __future__ import annotations

import argparse
import copy
import json
import time


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="832x256")
    ap.add_argument("--depth", type=int, default=50)
    ap.add_argument("--posenet", default="attention")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--snippets", type=int, default=3)
    args = ap.parse_args()

    import torch

    torch.set_num_threads(args.threads)
    from orbsfm.adapt.soa import SoaOptions, snippet_losses
    from orbsfm.data.snippets import normalize_rgb
    from orbsfm.models.depth import DepthNet
    from orbsfm.models.pose import make_posenet
    from orbsfm.orb.dense import densify

    w, h = (int(v) for v in args.size.split("x"))
    torch.manual_seed(0)
    depth_net, pose_net = DepthNet(args.depth), make_posenet(args.posenet)
    depth_net.train()
    pose_net.train()
    opt_soa = SoaOptions()
    L, k = opt_soa.snippet_length, opt_soa.iterations + 1
    rgb = torch.rand(1, L, 3, h, w)
    n_kp = 600
    xy = torch.stack([torch.rand(L, n_kp) * (w - 1), torch.rand(L, n_kp) * (h - 1)], -1)
    orb = densify(xy, torch.randint(0, 256, (L, n_kp, 32), dtype=torch.uint8), torch.rand(L, n_kp),
                  torch.full((L,), n_kp), h, w).view(1, L, 33, h, w) if pose_net.uses_orb else None
    K = torch.tensor([[[0.58 * w, 0, w / 2], [0, 1.92 * h, h / 2], [0, 0, 1]]])
    params = [*depth_net.parameters(), *pose_net.parameters()]
    times = []
    for _ in range(args.snippets + 1):
        t0 = time.perf_counter()
        opt = torch.optim.Adam(params, lr=opt_soa.lr)
        best = float("inf")
        for it in range(k):
            with torch.set_grad_enabled(it < k - 1):
                out = snippet_losses(depth_net, pose_net, rgb, normalize_rgb(rgb), orb, K, opt_soa.weights)
            sel = float((out["photometric"] + 0.5 * out["geometry"]).detach())
            if sel < best:
                best = sel
                _ = (copy.deepcopy(depth_net.state_dict()), copy.deepcopy(pose_net.state_dict()))
            if it < k - 1:
                opt.zero_grad(set_to_none=True)
                out["total"].backward()
                opt.step()
        times.append(time.perf_counter() - t0)
    print(json.dumps({"size": args.size, "depth": args.depth, "posenet": args.posenet, "threads": args.threads,
                      "params": sum(p.numel() for p in params), "warmup_s": round(times[0], 2),
                      "s_per_snippet": round(sorted(times[1:])[len(times[1:]) // 2], 2),
                      "all_s": [round(t, 2) for t in times[1:]]}))


if __name__ == "__main__":
    main()
