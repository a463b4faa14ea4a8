"""Known answers for each behaviour of the released code that orbsfm names as an option
(README, "Released behaviours"; config/kitti.yaml selects them). Every expected value
here is worked out by hand from the inputs; benchmarks/release_parity.py checks a whole
training step and SOA against the release's own files."""

from __future__ import annotations

import math

import pytest
import torch

from orbsfm.models import geometry as G
from orbsfm.models import losses as L
from orbsfm.models.loss_options import RELEASED_LOSS, LossOptions

pytestmark = pytest.mark.usefixtures("one_torch_thread")

EYE = torch.eye(3)[None]
STILL = torch.zeros(1, 6)


def _ramp(h: int = 4, w: int = 4) -> torch.Tensor:
    """(1, 1, h, w) whose value is the column index u."""
    return torch.arange(w, dtype=torch.float32).repeat(h, 1)[None, None]


def test_half_pixel_grid_samples_a_4x4_ramp_at_4u_over_3_minus_half():
    # normalised for align_corners=True, x = 2u/3 - 1, sampled with align_corners=False:
    # pixel ((x + 1) * 4 - 1) / 2 = 4u/3 - 0.5, clamped to [0, 3] by border padding
    img, depth = _ramp(), torch.ones(1, 1, 4, 4)
    aligned, valid, _, _ = G.inverse_warp_depth(img, depth, depth, STILL, EYE)
    half, _, _, _ = G.inverse_warp_depth(img, depth, depth, STILL, EYE, grid="half_pixel")
    assert torch.equal(aligned, img) and valid.all()
    assert torch.allclose(half[0, 0, 2], torch.tensor([0.0, 5 / 6, 13 / 6, 3.0]), atol=1e-6)


def test_the_identity_error_is_clamped_only_by_choice_one_pixel_decides():
    # normalised frames differ by more than 1: target 3, reference 0, no motion, so warped = reference.
    # warped error clamp(3) = 1; identity error 3 (released) keeps the pixel, clamped 1 drops it (1 < 1 is false)
    tgt, ref = torch.full((1, 3, 4, 4), 3.0), torch.zeros(1, 3, 4, 4)
    depth = torch.ones(1, 1, 4, 4)
    plain = dict(ssim=False, self_mask=False)
    released, _ = L.pair_loss(tgt, ref, depth, depth, STILL, torch.eye(3)[None], identity_clamp=False, **plain)
    ours, _ = L.pair_loss(tgt, ref, depth, depth, STILL, torch.eye(3)[None], identity_clamp=True, **plain)
    assert float(released) == 1.0 and float(ours) == 0.0
    assert float(L.l1_error(tgt, ref, clamp=False).max()) == 3.0 and float(L.l1_error(tgt, ref).max()) == 1.0


@pytest.mark.parametrize("pixels, channels, counted", [(3334, 3, True), (3333, 3, False), (10_001, 1, True),
                                                       (10_000, 1, False)])
def test_a_mask_of_10000_entries_or_fewer_counts_as_zero_without_gradient(pixels, channels, counted):
    x = torch.full((1, 1, 1, 20_000), 0.5, requires_grad=True)
    mask = torch.zeros(1, 1, 1, 20_000, dtype=torch.bool)
    mask[..., :pixels] = True
    m = L.mean_on_mask(x, mask, min_entries=10_000, channels=channels)
    assert float(m.detach()) == (0.5 if counted else 0.0)
    assert m.requires_grad == counted
    # orbsfm's rule: any non-empty mask counts, an empty one is a zero that keeps the graph
    assert float(L.mean_on_mask(x, mask).detach()) == 0.5
    empty = L.mean_on_mask(x, torch.zeros_like(mask))
    assert float(empty.detach()) == 0.0 and empty.requires_grad


def test_at_64x64_the_geometry_mask_is_too_small_and_the_photometric_one_is_not():
    # 4096 pixels: the photometric mask counts 3 x 4096 = 12288 > 10000 entries, the geometry one 4096
    g = torch.Generator().manual_seed(0)
    tgt, ref = torch.rand(1, 3, 64, 64, generator=g), torch.rand(1, 3, 64, 64, generator=g)
    depth = torch.full((1, 1, 64, 64), 2.0, requires_grad=True)
    K = torch.tensor([[[50.0, 0, 31.5], [0, 50.0, 31.5], [0, 0, 1]]])
    pose = torch.tensor([[0.0, 0, 0.01, 0, 0, 0]])
    photo, geo = L.pair_loss(tgt, ref, depth, depth, pose, K, auto_mask=False, min_mask_entries=10_000)
    assert float(photo.detach()) > 0 and photo.requires_grad
    assert float(geo) == 0.0 and not geo.requires_grad


def test_zeros_padding_exact_moves_out_of_range_samples_to_an_exact_zero():
    ones = torch.ones(1, 1, 4, 4)
    g = torch.tensor([[[[1.1, 0.0]]]])  # x = 1.1: pixel (1.1 + 1) / 2 * 3 = 3.15, inside the padding
    mixed = G.sample_normalised(ones, g, "zeros")
    exact = G.sample_normalised(ones, g, "zeros", zeros_outside="exact")
    assert math.isclose(float(mixed), 0.85, rel_tol=1e-6) and float(exact) == 0.0
    # border padding is unaffected (train.sh's)
    assert float(G.sample_normalised(ones, g, "border", zeros_outside="exact")) == 1.0


def test_the_strict_in_image_test_drops_a_pixel_5e_4_px_outside():
    # K = I, depth 1, tx = 5e-4: every pixel moves 5e-4 px right; the last column lands outside
    depth = torch.ones(1, 1, 3, 5, dtype=torch.float64)
    pose = torch.tensor([[5e-4, 0, 0, 0, 0, 0]], dtype=torch.float64)
    K = torch.eye(3, dtype=torch.float64)[None]
    _, _, tolerant = G._reproject(depth, pose, K, "tolerant")
    _, _, strict = G._reproject(depth, pose, K, "strict")
    assert int(tolerant.sum()) == 15 and int(strict.sum()) == 12
    assert not strict[0, 0, :, 4].any()
    # and it takes no z test: a point 1e-4 in front of the camera is clamped to 1e-3, still in view
    _, z, valid = G._reproject(torch.full((1, 1, 3, 5), 1e-4, dtype=torch.float64), torch.zeros(1, 6,
                               dtype=torch.float64), K, "strict")
    assert float(z.min()) == G.Z_EPS and bool(valid[0, 0, 0, 0])


def test_smoothness_on_depth_or_disparity_of_a_1_2_3_ramp():
    # depth rows [1, 2, 3], flat image: mean-normalised depth [0.5, 1, 1.5] -> mean |dx| = 0.5;
    # disparity [1, 1/2, 1/3] / (11/18) = [18/11, 9/11, 6/11] -> mean |dx| = 6/11; |dy| = 0
    d = torch.tensor([[1.0, 2.0, 3.0]] * 2)[None, None]
    imgs = torch.zeros(1, 3, 3, 2, 3)
    depths = d[:, None].expand(1, 3, 1, 2, 3)
    pair = {(1, 0): (STILL, STILL)}
    on_depth = L.frame_pairs_loss(imgs, depths, pair, EYE, smooth="depth")["smoothness"]
    on_disp = L.frame_pairs_loss(imgs, depths, pair, EYE, smooth="disparity")["smoothness"]
    assert math.isclose(float(on_depth), 3 * 0.5, rel_tol=1e-6)
    assert math.isclose(float(on_disp), 3 * 6 / 11, rel_tol=1e-6)


def test_the_photometric_l1_on_normalised_frames_is_divided_by_the_std():
    # gray 0.2 against gray 0.4, no motion: L1 0.2 on [0, 1] frames, 0.2 / 0.225 on normalised ones
    from orbsfm.data.snippets import normalize_rgb

    tgt, ref = torch.full((1, 3, 4, 4), 0.2), torch.full((1, 3, 4, 4), 0.4)
    depth = torch.ones(1, 1, 4, 4)
    kw = dict(ssim=False, self_mask=False, auto_mask=False)
    unit, _ = L.pair_loss(tgt, ref, depth, depth, STILL, EYE, **kw)
    norm, _ = L.pair_loss(normalize_rgb(tgt), normalize_rgb(ref), depth, depth, STILL, EYE, **kw)
    assert math.isclose(float(unit), 0.2, rel_tol=1e-6) and math.isclose(float(norm), 0.2 / 0.225, rel_tol=1e-5)


def test_unknown_loss_options_are_named():
    from orbsfm.errors import InvalidValueError

    with pytest.raises(InvalidValueError, match="unknown loss option"):
        L.frame_pairs_loss(torch.zeros(1, 2, 3, 4, 4), torch.ones(1, 2, 1, 4, 4), {(0, 1): (STILL, STILL)}, EYE,
                           use_ssim=False)
    with pytest.raises(InvalidValueError, match="loss option grid must be one of"):
        LossOptions(grid="centre")
    with pytest.raises(InvalidValueError, match=r"unknown loss option\(s\): \['gird'\]"):
        LossOptions.from_mapping({"gird": "half_pixel"})
    assert LossOptions.from_mapping(RELEASED_LOSS.to_dict()) == RELEASED_LOSS


# ------------------------------------------------------------------ trainer-level behaviours
@pytest.fixture(scope="module")
def tiny_trainer_sets(tiny_trees, tmp_path_factory):
    from conftest import make_stores
    from orbsfm.data.snippets import SnippetDataset
    from orbsfm.orb.params import OrbParams

    prep, orb = make_stores(tiny_trees, tmp_path_factory.mktemp("released_trainer"), (128, 64), OrbParams(nlevels=3))
    return None, SnippetDataset(prep, orb)


def _trainer(sets, tmp_path, **overrides):
    from orbsfm.train.options import RunOptions
    from orbsfm.train.trainer import Trainer

    values = dict(posenet="attention", depth_encoder=18, depth_width=0.25, pose_width=0.25, iterations=2,
                  batch_size=2, num_workers=0, seed=3, **overrides)
    return Trainer(RunOptions.from_mapping(values), sets[1], None, tmp_path, device="cpu")


def test_the_released_flip_puts_cx_at_w_minus_cx(tiny_trainer_sets, tmp_path):
    batch = torch.utils.data.default_collate([tiny_trainer_sets[1][i] for i in range(2)])
    w, cx = batch["rgb"].shape[-1], float(batch["K"][0, 0, 2])
    for flip_cx, expected in (("w-1-cx", (w - 1) - cx), ("w-cx", w - cx)):
        tr = _trainer(tiny_trainer_sets, tmp_path, flip_cx=flip_cx)
        it = next(i for i in range(50) if (torch.rand(2, generator=torch.Generator().manual_seed(3 * 7919 + i))
                                           < 0.5).all())  # both snippets flipped
        out = tr.process_batch(batch, it)
        assert torch.allclose(out["K"][:, 0, 2], torch.tensor([expected] * 2)), flip_cx


def test_depth_batches_frame_runs_the_depthnet_per_position_target_first(tiny_trainer_sets, tmp_path):
    from orbsfm.train.trainer import predict_depths

    tr = _trainer(tiny_trainer_sets, tmp_path)
    net = tr.depth_net.train()
    x = torch.randn(2, 3, 3, 64, 128, generator=torch.Generator().manual_seed(0))
    bn = net.encoder.bn1
    start = {k: v.clone() for k, v in net.state_dict().items()}
    per_frame = predict_depths(net, x, 1, "frame", target=1)[0]
    stats_frame = bn.running_mean.clone()
    net.load_state_dict(start)
    by_hand = {f: 1.0 / net(x[:, f], all_scales=False) for f in (1, 0, 2)}  # target, then the references
    assert torch.allclose(bn.running_mean, stats_frame, rtol=0, atol=0)  # the same order of BatchNorm updates
    assert torch.equal(per_frame, torch.stack([by_hand[0], by_hand[1], by_hand[2]], 1))
    net.load_state_dict(start)
    together = predict_depths(net, x, 1, "snippet")[0]
    assert not torch.allclose(together, per_frame)  # train-mode BatchNorm saw other statistics
    net.eval()
    assert torch.allclose(predict_depths(net, x, 1, "snippet")[0], predict_depths(net, x, 1, "frame")[0], atol=1e-6)


def test_upsampled_depth_sums_full_size_scales_and_smooths_scale_0_only(tiny_trainer_sets, tmp_path):
    from orbsfm.models.losses import snippet_loss

    loss = {**RELEASED_LOSS.to_dict(), "min_mask_entries": 0}
    tr = _trainer(tiny_trainer_sets, tmp_path, loss_scales=2, loss=loss)
    batch = torch.utils.data.default_collate([tiny_trainer_sets[1][i] for i in range(2)])
    inputs = tr.process_batch(batch, None)
    torch.manual_seed(0)
    with torch.no_grad():
        tr.depth_net.eval(), tr.pose_net.eval()
        total = tr.compute_losses(inputs)
        d0, d1 = tr.predict_depths(inputs["net_rgb"])
        poses = tr.predict_poses(inputs["net_rgb"], inputs["orb"])
        up = torch.nn.functional.interpolate(d1.flatten(0, 1), d0.shape[-2:], mode="nearest").view_as(d0)
        opts = LossOptions.from_mapping(loss).pair_options()
        s0 = snippet_loss(inputs["net_rgb"], d0, poses, inputs["K"], **opts)
        s1 = snippet_loss(inputs["net_rgb"], up, poses, inputs["K"], **opts)
    assert torch.allclose(total["photometric"], s0["photometric"] + s1["photometric"], rtol=1e-6)
    assert torch.allclose(total["geometry"], s0["geometry"] + s1["geometry"], rtol=1e-6)
    assert torch.equal(total["smoothness"], s0["smoothness"])
    w = tr.opt.weights
    expected = w.photometric * total["photometric"] + w.smoothness * total["smoothness"] + w.geometry * total["geometry"]
    assert torch.allclose(total["total"], expected, rtol=1e-6)


def test_one_shared_squeeze_conv_is_one_parameter_in_the_optimizer(tiny_trainer_sets, tmp_path):
    shared = _trainer(tiny_trainer_sets, tmp_path, pose_shared_squeeze=True)
    two = _trainer(tiny_trainer_sets, tmp_path)
    assert len(shared.pose_net.decoder.squeeze) == 1 and len(two.pose_net.decoder.squeeze) == 2
    n = lambda tr: sum(p.numel() for p in tr.pose_net.parameters())
    squeeze = sum(p.numel() for p in two.pose_net.decoder.squeeze[0].parameters())
    assert n(two) - n(shared) == squeeze
