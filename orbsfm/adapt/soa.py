"""Selective online adaptation (paper Algorithm 1) over one test sequence.

For the pair (t, t+1) the snippet is frames t .. t+L-1 with frame t as the
target (as released). Per snippet, ``iterations`` = k Adam steps on the
training loss update both networks (or only their decoders), with k + 1
forward passes around them (Algorithm 1's ``for n = 0 to k``; the update after
the last pass is dropped, since the selection overrides it). With ``selective`` the weights of the pass with the lowest selection
loss are kept (so a step that made things worse is undone) and that pass's
pose is the output; without it the last pass's weights and pose are kept. The
kept weights carry on to the next snippet. The last L-2 pairs, which have no
full snippet, are predicted without adaptation (as released). The released
code's "k = 2" (look, step, look again) is ``iterations: 1`` here.

Differences between the paper and the released code are named options
(DESIGN.md section 7): ``selection_loss`` (paper: photometric + 0.5 geometric;
released: photometric), ``reset_optimizer`` (released: a new Adam per
snippet with selection, one for the sequence without), ``unselected_update``
(released without selection: a step after every pass, the pose from a last
look), ``batchnorm`` (released: train mode), ``adapt`` (both networks; the
released ``--part``: the decoders), and the training loss's own options
(``loss``, ``depth_batches``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import torch

from orbsfm.adapt.options import SoaOptions
from orbsfm.errors import InvalidValueError, NonFiniteError
from orbsfm.infer.trajectory import batch_inputs
from orbsfm.models.loss_options import LossOptions
from orbsfm.models.losses import frame_pairs_loss
from orbsfm.train.options import LossWeights
from orbsfm.train.trainer import predict_depths

__all__ = ["SoaOptions", "SoaRecord", "adapt_sequence", "adaptable_parameters", "snippet_losses"]

@dataclass
class SoaRecord:
    """What adaptation did, per pair (t, t+1); NaN / -1 where a pair was not adapted.

    Attributes:
        losses: (N-1, k + 1) selection loss of every pass.
        update_losses: (N-1, k + 1) training loss of every pass.
        selected: (N-1,) index of the pass whose weights and pose were kept (k + 1,
            one past the passes, for ``unselected_update="every_pass"``: a look after
            the last step, whose loss is not computed).
        vectors: (N-1, 6) output pose vectors.
        adapted: (N-1,) bool.
    """

    losses: np.ndarray
    update_losses: np.ndarray
    selected: np.ndarray
    vectors: np.ndarray
    adapted: np.ndarray


def snippet_losses(depth_net: torch.nn.Module, pose_net: torch.nn.Module, rgb: torch.Tensor,
                   net_rgb: torch.Tensor, orb: torch.Tensor | None, K: torch.Tensor,
                   weights: LossWeights, pairs: str = "target_first", loss: LossOptions | None = None,
                   depth_batches: str = "snippet") -> dict[str, torch.Tensor]:
    """Losses of one snippet: frame 0 against every other (``target_first``) or
    each frame against the next (``consecutive``), both directions.

    Args:
        rgb, net_rgb: (1, L, 3, H, W) in [0, 1] and normalised.
        orb: (1, L, 33, H, W) or None.
        K: (1, 3, 3).
        loss: the loss's behaviours (default :class:`LossOptions`); with
            ``images="normalised"`` the loss compares ``net_rgb``.
        depth_batches: :func:`orbsfm.train.trainer.predict_depths`'s ``batches`` (target = frame 0).

    Returns:
        photometric, geometry and smoothness (summed over references, both
        directions and frames, as the training loss is), ``arc`` (with ``weights.arc``), total, and ``pose``
        (1, 6) = frame 0 -> 1.
    """

    loss = loss or LossOptions()
    length = rgb.shape[1]
    depths = predict_depths(depth_net, net_rgb, 1, depth_batches, target=0)[0]  # (1, L, 1, H, W)
    pair = lambda a, c, x: torch.cat([x[:, a], x[:, c]], 1)
    o = (lambda a, c: None) if orb is None else (lambda a, c: pair(a, c, orb))
    frame_pairs = [(0, j) for j in range(1, length)] if pairs == "target_first" else \
        [(j, j + 1) for j in range(length - 1)]
    pair_poses = {}
    for a, j in frame_pairs:
        if getattr(pose_net, "antisymmetric", False):  # both orders in one pass
            pair_poses[a, j] = pose_net.forward_and_reverse(pair(a, j, net_rgb), o(a, j))
        else:
            pair_poses[a, j] = pose_net(pair(a, j, net_rgb), o(a, j)), pose_net(pair(j, a, net_rgb), o(j, a))
    images = net_rgb if loss.images == "normalised" else rgb
    losses = frame_pairs_loss(images, depths, pair_poses, K, (weights.photometric, weights.smoothness, weights.geometry),
                              **loss.pair_options())
    if weights.arc > 0:  # the arc prior over every pose of the snippet, both orders
        from orbsfm.models.losses import arc_prior

        losses["arc"] = arc_prior(torch.cat([p for both in pair_poses.values() for p in both]))
        losses["total"] = losses["total"] + weights.arc * losses["arc"]
    return {**losses, "pose": pair_poses[0, 1][0] if (0, 1) in pair_poses else None}


def _set_bn_mode(module: torch.nn.Module, mode: str) -> None:
    module.train()
    if mode == "eval":
        for m in module.modules():
            if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
                m.eval()


def adaptable_parameters(depth_net: torch.nn.Module, pose_net: torch.nn.Module, adapt: str) -> list[torch.nn.Parameter]:
    """Every parameter (``all``); the two decoders' (``decoders``: the released ``--part``,
    whose names hold "decoder"); or all but the encoders' (``except_encoders``)."""
    named = [*depth_net.named_parameters(), *pose_net.named_parameters()]
    if adapt == "all":
        return [p for _, p in named]
    if adapt == "decoders":
        return [p for n, p in named if n.split(".")[0] == "decoder"]
    return [p for n, p in named if not n.split(".")[0].endswith("encoder")]


def adapt_sequence(depth_net: torch.nn.Module, pose_net: torch.nn.Module, snippets, options: SoaOptions,
                   device: str | torch.device = "cpu", densify_options: dict | None = None,
                   progress: bool = False) -> tuple[np.ndarray, SoaRecord]:
    """Run SOA along one sequence; the networks are adapted in place (pass copies).

    Args:
        snippets: a SnippetDataset of ``length = options.snippet_length`` over ONE
            sequence; snippet i covers frames i .. i+L-1.

    Returns:
        (vectors (N-1, 6) of the pairs (t, t+1), record).
    """
    # One function on purpose: Algorithm 1's loop (passes, selection, restore) reads best
    # as one piece beside the paper; the snippet loss and the bookkeeping are outside it.
    from tqdm import tqdm

    if snippets.length != options.snippet_length:
        raise InvalidValueError(f"snippets have {snippets.length} frames, options say {options.snippet_length}")
    L, k = options.snippet_length, options.iterations + 1  # k = passes here
    n_pairs = len(snippets) + L - 2
    rec = SoaRecord(np.full((n_pairs, k), np.nan), np.full((n_pairs, k), np.nan), np.full(n_pairs, -1),
                    np.zeros((n_pairs, 6)), np.zeros(n_pairs, bool))
    params = adaptable_parameters(depth_net, pose_net, options.adapt)
    for p in [*depth_net.parameters(), *pose_net.parameters()]:
        p.requires_grad_(False)
    for p in params:
        p.requires_grad_(True)
    make_opt = lambda: torch.optim.Adam(params, lr=options.lr)
    reset = options.reset_optimizer == "snippet" or (options.reset_optimizer == "when_selective" and options.selective)
    # the released code without selection: a step after every pass, then one more look for the pose
    every_pass = not options.selective and options.unselected_update == "every_pass"
    # no step (the BatchNorm-only control), no optimizer: building Adam imports torch._dynamo, 2-4 s
    takes_steps = k > 1 or every_pass
    opt = make_opt() if takes_steps else None
    uses_orb = getattr(pose_net, "uses_orb", True)
    _set_bn_mode(depth_net, options.batchnorm)
    _set_bn_mode(pose_net, options.batchnorm)

    def select(out: dict[str, torch.Tensor]) -> float:
        if options.selection_loss == "photometric":
            return float(out["photometric"].detach())
        return float((out["photometric"] + options.selection_geometry_weight * out["geometry"]).detach())

    for t in tqdm(range(len(snippets)), desc="adapt", unit="snippet", disable=not progress):
        rgb, net_rgb, orb, K = batch_inputs([snippets[t]], device, densify_options, with_orb=uses_orb)
        if reset and takes_steps:
            opt = make_opt()
        best, best_state, best_pose = np.inf, None, None
        for it in range(k):
            steps = it < k - 1 or every_pass
            with torch.set_grad_enabled(steps):  # the last pass only looks (but with every_pass)
                out = snippet_losses(depth_net, pose_net, rgb, net_rgb, orb, K, options.weights, options.pairs,
                                     options.loss, options.depth_batches)
            sel = select(out)
            if not np.isfinite(sel):
                raise NonFiniteError(f"non-finite SOA loss at pair {t}, pass {it}")
            rec.losses[t, it], rec.update_losses[t, it] = sel, float(out["total"].detach())
            keep = sel < best if options.selective else True
            if keep or it == 0:
                best, best_pose = sel, out["pose"].detach()
                rec.selected[t] = it
                if options.selective and k > 1:
                    best_state = (copy.deepcopy(depth_net.state_dict()), copy.deepcopy(pose_net.state_dict()))
            if steps:
                opt.zero_grad(set_to_none=True)
                out["total"].backward()
                opt.step()
        if every_pass:  # the final weights' look at the pair: its pose is the output
            with torch.no_grad():
                o = None if orb is None else torch.cat([orb[:, 0], orb[:, 1]], 1)
                best_pose = pose_net(torch.cat([net_rgb[:, 0], net_rgb[:, 1]], 1), o)
            rec.selected[t] = k
        if best_state is not None and rec.selected[t] != k - 1:
            depth_net.load_state_dict(best_state[0])
            pose_net.load_state_dict(best_state[1])
        rec.vectors[t] = best_pose.double().cpu().numpy()[0]
        rec.adapted[t] = True
    # the last L-2 pairs: no full snippet left; pose from the last snippet's frames, no update
    if L > 2 and len(snippets):
        rgb, net_rgb, orb, _ = batch_inputs([snippets[len(snippets) - 1]], device, densify_options,
                                            with_orb=uses_orb)
        with torch.no_grad():
            for j in range(1, L - 1):
                o = None if orb is None else torch.cat([orb[:, j], orb[:, j + 1]], 1)
                v = pose_net(torch.cat([net_rgb[:, j], net_rgb[:, j + 1]], 1), o)
                rec.vectors[len(snippets) - 1 + j] = v.double().cpu().numpy()[0]
    return rec.vectors, rec
