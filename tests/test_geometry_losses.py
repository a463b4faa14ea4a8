"""Known-answer tests of orbsfm.models.geometry / losses on the synthetic world (exact depth and pose)."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

import reference_geometry as core_geometry
from orbsfm.core.geometry import scale_intrinsics
from orbsfm.models import geometry as G
from orbsfm.models import losses as L

SIZE = (416, 128)  # (W, H)
SKY_DEPTH = 1000.0


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def scene() -> dict:
    """3 consecutive rendered frames of drive seed 12 with exact depth and relative poses."""
    from orbsfm.synth import layouts, rig
    from orbsfm.synth.render import render, shade

    drive = layouts.make_drive(seed=12, frames=3)
    T_wc = layouts.camera_poses_odometry(drive)
    K = rig.intrinsics(SIZE)
    rgb, depth, sky = [], [], []
    for i in range(3):
        r = render(drive.world, K, T_wc[i], *SIZE)
        rgb.append(shade(r, "clone").astype(np.float32) / 255.0)
        sky.append(~np.isfinite(r.depth))
        depth.append(np.where(np.isfinite(r.depth), r.depth, SKY_DEPTH).astype(np.float32))
    # T_b_a = inv(T_w_b) @ T_w_a maps camera a into camera b; target = frame 1
    rel = {(b, a): np.linalg.inv(T_wc[b]) @ T_wc[a] for a in range(3) for b in range(3)}
    return {
        "rgb": rgb, "depth": depth, "sky": sky, "K": K, "rel": rel,
        "img": [torch.from_numpy(x).permute(2, 0, 1)[None] for x in rgb],
        "d": [torch.from_numpy(x)[None, None] for x in depth],
        "Kt": torch.from_numpy(K).float()[None],
        # pose vector a -> b (maps camera-a points into camera b)
        "pose": {(a, b): G.mat2pose_vec(torch.from_numpy(rel[(b, a)])[None]).float() for a in range(3) for b in range(3)},
    }


def _rx(a):
    return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])


def _ry(a):
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def _rz(a):
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


# 1. pose vectors ---------------------------------------------------------------------------------

def test_pose_vec_round_trip_and_euler_order():
    g = torch.Generator().manual_seed(0)
    vec = torch.cat([torch.randn(64, 3, generator=g, dtype=torch.float64),
                     (torch.rand(64, 3, generator=g, dtype=torch.float64) - 0.5) * 2.8], 1)  # |ry| < pi/2
    T = G.pose_vec2mat(vec)
    assert T.shape == (64, 3, 4)
    assert torch.allclose(G.mat2pose_vec(T), vec, atol=1e-6)
    assert torch.allclose(G.pose_vec2mat(G.mat2pose_vec(T)), T, atol=1e-6)
    for k in range(4):
        tx, ty, tz, rx, ry, rz = vec[k].tolist()
        ref = np.eye(4)[:3]
        ref[:, :3] = _rx(rx) @ _ry(ry) @ _rz(rz)
        ref[:, 3] = [tx, ty, tz]
        np.testing.assert_allclose(T[k].numpy(), ref, atol=1e-12)
    H = G.to_homogeneous(T)
    assert H.shape == (64, 4, 4)
    assert torch.equal(H[:, 3], torch.tensor([0, 0, 0, 1.0], dtype=torch.float64).expand(64, 4))
    assert torch.allclose(G.mat2pose_vec(H), vec, atol=1e-6)


def test_gt_pose_vectors_round_trip(scene):
    for (a, b), v in scene["pose"].items():
        T = torch.from_numpy(scene["rel"][(b, a)])[None]
        assert torch.allclose(G.pose_vec2mat(v.double()), T[:, :3], atol=1e-6)
        assert torch.allclose(G.pose_vec2mat(G.mat2pose_vec(T)), T[:, :3], atol=1e-9)


# 2. warping --------------------------------------------------------------------------------------

def test_backproject_project_identity():
    depth = torch.rand(2, 1, 5, 7) + 1.0
    K = torch.tensor([[50.0, 0, 3.0], [0, 40.0, 2.0], [0, 0, 1]]).expand(2, 3, 3)
    pts = G.backproject(depth, torch.linalg.inv(K))
    assert pts.shape == (2, 3, 5, 7)
    assert torch.allclose(pts[:, 2:], depth)
    uv, z = G.project(pts, K, torch.eye(4)[:3].expand(2, 3, 4))
    grid = G.pixel_grid(5, 7)
    assert torch.allclose(uv, grid[:2].permute(1, 2, 0).expand(2, 5, 7, 2), atol=1e-4)
    assert torch.allclose(z, depth)


def test_inverse_warp_identity_is_exact(scene):
    img, d, K = scene["img"][1].double(), scene["d"][1].double(), scene["Kt"].double()
    for mode in ("border", "zeros"):
        w, valid, z = G.inverse_warp(img, d, torch.zeros(1, 6, dtype=torch.float64), K, padding_mode=mode)
        assert valid.dtype == torch.bool and valid.all()
        assert (w - img)[..., 1:-1, 1:-1].abs().max() < 1e-9
        assert torch.allclose(z, d, rtol=1e-12)
    # float32: round-off of K @ K^-1 only
    w, valid, _ = G.inverse_warp(scene["img"][1], scene["d"][1], torch.zeros(1, 6), scene["Kt"])
    assert valid.all() and (w - scene["img"][1]).abs().max() < 1e-4


def test_inverse_warp_gt_matches_target_and_numpy(scene):
    ok = 0
    for ref in (0, 2):
        w, valid, z = G.inverse_warp(scene["img"][ref], scene["d"][1], scene["pose"][(1, ref)], scene["Kt"])
        m = valid[0, 0].numpy() & ~scene["sky"][1]
        assert m.mean() > 0.5
        diff = (w - scene["img"][1]).abs().mean(1)[0].numpy()
        assert diff[m].mean() < 0.02  # measured 0.0125 (ref 0)
        wn, vn, zn = core_geometry.inverse_warp(scene["rgb"][ref], scene["depth"][1], scene["rel"][(ref, 1)], scene["K"])
        mm = m & vn
        assert (valid[0, 0].numpy() == vn).mean() > 0.999
        dd = np.abs(w[0].permute(1, 2, 0).numpy() - wn).max(-1)[mm]
        # cv2.remap interpolates with 1/32-pixel fixed-point weights: mean 4e-4, p99 3e-3 measured
        assert dd.mean() < 1e-3 and np.percentile(dd, 99) < 1e-2
        np.testing.assert_allclose(z[0, 0].numpy()[mm], zn[mm], rtol=1e-4)
        ok += 1
    assert ok == 2


# 3. losses with GT and perturbed poses ------------------------------------------------------------

def _pair(scene, pose, ref=0):
    return [x.item() for x in L.pair_loss(scene["img"][1], scene["img"][ref], scene["d"][1], scene["d"][ref],
                                          pose, scene["Kt"])]


@torch.no_grad()
def test_losses_near_zero_at_gt_and_rise_with_perturbation(scene):
    gt = scene["pose"][(1, 0)]
    photo, geo = _pair(scene, gt)
    assert photo < 0.05 and geo < 0.02  # measured ~0.028 and ~0.0016
    seq_t, seq_r = [(photo, geo)], [(photo, geo)]
    for dt in (0.1, 0.3, 1.0):
        p = gt.clone()
        p[0, 0] += dt
        seq_t.append(tuple(_pair(scene, p)))
    for deg in (1.0, 3.0):
        p = gt.clone()
        p[0, 4] += math.radians(deg)
        seq_r.append(tuple(_pair(scene, p)))
    for seq in (seq_t, seq_r):
        for k in (0, 1):
            vals = [s[k] for s in seq]
            assert all(a < b for a, b in zip(vals, vals[1:])), (k, vals)


@torch.no_grad()
def test_still_share_keeps_a_still_cameras_static_pixels_and_leaves_a_moving_pair_alone(scene):
    """A still camera (the target against itself) and a creeping pose: the auto-mask keeps no
    pixel (the unwarped error is 0), so the loss is an empty mean and says nothing; with
    ``still_share`` every in-image pixel counts, exactly as without the auto-mask, and the loss
    grows with the creep. A real moving pair (frames 1 and 0 at the true pose) keeps most of
    its pixels, and ``still_share`` leaves its loss bit for bit as it was."""
    tgt, d, K = scene["img"][1], scene["d"][1], scene["Kt"]
    creep = scene["pose"][(1, 0)] * 0.3
    plain = L.pair_loss(tgt, tgt, d, d, creep, K)
    assert plain[0].item() == 0 and plain[1].item() == 0
    still = L.pair_loss(tgt, tgt, d, d, creep, K, still_share=0.5)
    assert [x.item() for x in still] == [x.item() for x in L.pair_loss(tgt, tgt, d, d, creep, K, auto_mask=False)]
    losses = [L.pair_loss(tgt, tgt, d, d, scene["pose"][(1, 0)] * f, K, still_share=0.5)[0].item() for f in (0, 0.3, 1)]
    assert losses[0] < 1e-4 < losses[1] < losses[2]  # the identity warp: float rounding only
    gt, ref = scene["pose"][(1, 0)], scene["img"][0]
    warped, valid, _, _ = G.inverse_warp_depth(ref, d, scene["d"][0], gt, K, "border")
    kept = (valid & L.auto_mask(L.l1_error(tgt, warped), L.l1_error(tgt, ref))).sum() / valid.sum()
    assert kept > 0.5
    assert ([x.item() for x in L.pair_loss(tgt, ref, d, scene["d"][0], gt, K, still_share=0.5)]
            == [x.item() for x in L.pair_loss(tgt, ref, d, scene["d"][0], gt, K)])


def test_geometry_consistency_values():
    a = torch.full((1, 1, 2, 2), 3.0)
    assert torch.equal(L.geometry_consistency(a, a), torch.zeros_like(a))
    assert torch.allclose(L.geometry_consistency(a, 3 * a), torch.full_like(a, 0.5))
    assert torch.allclose(L.self_discovered_mask(L.geometry_consistency(a, 3 * a)), torch.full_like(a, 0.5))
    m = L.auto_mask(torch.tensor([[[[0.1, 0.3]]]]), torch.tensor([[[[0.2, 0.2]]]]))
    assert m.tolist() == [[[[True, False]]]]


# 4. SSIM and smoothness --------------------------------------------------------------------------

def test_ssim_and_photometric_error(scene):
    img = scene["img"][1]
    ssim = L.SSIM()
    assert ssim(img, img).abs().max() < 1e-4
    other = scene["img"][0]
    s = ssim(img, other)
    assert s.shape == img.shape and s.mean() > 0.01 and s.min() >= 0 and s.max() <= 1
    e = L.photometric_error(img, other)
    assert e.shape == (1, 1, *img.shape[-2:])
    expected = 0.15 * (img - other).abs().mean(1, keepdim=True) + 0.85 * s.mean(1, keepdim=True)
    assert torch.allclose(e, expected, atol=1e-6)
    assert L.photometric_error(img, img).abs().max() < 1e-4


def test_smoothness():
    g = torch.Generator().manual_seed(1)
    img = torch.rand(2, 3, 16, 20, generator=g)
    assert L.edge_aware_smoothness(torch.full((2, 1, 16, 20), 0.7), img) == 0
    assert L.edge_aware_smoothness(torch.rand(2, 1, 16, 20, generator=g) + 0.1, img) > 0
    # scale invariance of the mean-normalised disparity
    disp = torch.rand(2, 1, 16, 20, generator=g) + 0.1
    assert torch.allclose(L.edge_aware_smoothness(disp, img), L.edge_aware_smoothness(5 * disp, img))
    # a disparity step on an image edge costs less than the same step on a flat image
    step = torch.ones(1, 1, 16, 20)
    step[..., 10:] = 2.0
    edge_img = torch.zeros(1, 3, 16, 20)
    edge_img[..., 10:] = 1.0
    flat = L.edge_aware_smoothness(step, torch.zeros(1, 3, 16, 20))
    edge = L.edge_aware_smoothness(step, edge_img)
    assert 0 < edge < flat
    assert torch.allclose(edge, flat * math.exp(-1.0))


# 5. gradients ------------------------------------------------------------------------------------

def _snippet(scene):
    imgs = torch.stack([scene["img"][i][0] for i in range(3)])[None]  # (1, 3, 3, H, W)
    depths = torch.stack([scene["d"][i][0] for i in range(3)])[None]  # (1, 3, 1, H, W)
    P = scene["pose"]
    return imgs, depths, [P[(1, 0)], P[(1, 2)]], [P[(0, 1)], P[(2, 1)]]


def test_snippet_loss_gt_and_gradients(scene):
    imgs, depths, fwd, inv = _snippet(scene)
    with torch.no_grad():
        out = _snippet_checks(scene, imgs, depths, fwd, inv)
    # gradients at half resolution (2 CPU cores): nearest-downsampled exact depth, scaled K
    imgs = F.avg_pool2d(imgs[0], 2)[None]
    depths = depths[0, :, :, ::2, ::2][None]
    K = torch.from_numpy(scale_intrinsics(scene["K"], SIZE, (SIZE[0] // 2, SIZE[1] // 2))).float()[None]
    depth_var = (depths * 1.05).requires_grad_(True)
    pose_var = torch.cat(fwd, 0).clone().view(1, 2, 6)
    pose_var[0, :, 0] += 0.05
    pose_var.requires_grad_(True)
    out = L.snippet_loss(imgs, depth_var, pose_var, K, poses_inv=torch.cat(inv, 0).view(1, 2, 6))
    out["total"].backward()
    assert depth_var.grad is not None and depth_var.grad.abs().sum() > 0
    assert torch.isfinite(depth_var.grad).all()
    assert pose_var.grad is not None and (pose_var.grad.abs().sum(-1) > 0).all()


def _snippet_checks(scene, imgs, depths, fwd, inv):
    out = L.snippet_loss(imgs, depths, fwd, scene["Kt"], poses_inv=inv)
    assert set(out) == {"total", "photometric", "smoothness", "geometry"}
    assert out["photometric"] < 4 * 0.05 and out["geometry"] < 4 * 0.02
    assert torch.allclose(out["total"], out["photometric"] + 0.1 * out["smoothness"] + 0.5 * out["geometry"])
    d = {"tgt_to_ref0": fwd[0], "tgt_to_ref2": fwd[1], "ref0_to_tgt": inv[0], "ref2_to_tgt": inv[1]}
    assert torch.allclose(L.snippet_loss(imgs, depths, d, scene["Kt"])["total"], out["total"])
    # the photometric sum is exactly the 4 pair terms
    p = sum(L.pair_loss(imgs[:, 1], imgs[:, k], depths[:, 1], depths[:, k], fwd[j], scene["Kt"])[0]
            + L.pair_loss(imgs[:, k], imgs[:, 1], depths[:, k], depths[:, 1], inv[j], scene["Kt"])[0]
            for j, k in ((0, 0), (1, 2)))
    assert torch.allclose(p, out["photometric"])
    return out


def test_pair_loss_no_valid_pixel_gives_graph_zero(scene):
    d = scene["d"][1][..., :8, :8].clone().requires_grad_(True)
    img = scene["img"][1][..., :8, :8]
    pose = torch.tensor([[0.0, 0.0, -2000.0, 0.0, 0.0, 0.0]])  # everything behind the camera
    photo, geo = L.pair_loss(img, img, d, d, pose, scene["Kt"])
    assert photo.item() == 0 and geo.item() == 0
    (photo + geo).backward()
    assert d.grad is not None


def test_end_to_end_networks_get_gradients(scene):
    from orbsfm.models.depth import DepthNet
    from orbsfm.models.pose import make_posenet

    torch.manual_seed(0)
    h, w = 64, 96  # multiples of 32; H >= 64 for the decoder's reflection padding at 1/32 scale
    K = torch.from_numpy(scale_intrinsics(scene["K"], SIZE, (w, h))).float()[None]
    imgs = F.interpolate(torch.cat(scene["img"]), size=(h, w), mode="bilinear", align_corners=False)  # (3, 3, h, w)
    depth_net, pose_net = DepthNet(depth=18), make_posenet("baseline")
    disps = depth_net(imgs, all_scales=True)  # frames batched: 4 scales of (3, 1, h/2^s, w/2^s)
    tgt, refs = imgs[1:2], (imgs[0:1], imgs[2:3])
    pairs = torch.cat([torch.cat([tgt, r], 1) for r in refs] + [torch.cat([r, tgt], 1) for r in refs])
    poses = pose_net(pairs)  # (4, 6): tgt->ref0, tgt->ref2, ref0->tgt, ref2->tgt
    total = 0.0
    for disp in disps:  # monodepth2-style: every scale upsampled to full resolution
        disp = F.interpolate(disp, size=(h, w), mode="bilinear", align_corners=False)
        depths = (1.0 / disp)[None]  # (1, 3, 1, h, w)
        out = L.snippet_loss(imgs[None], depths, [poses[0:1], poses[1:2]], K,
                             poses_inv=[poses[2:3], poses[3:4]])
        total = total + out["total"]
    total.backward()
    for net in (depth_net, pose_net):
        missing = [n for n, p in net.named_parameters() if p.grad is None]
        assert not missing, missing


# 6. shape checks ---------------------------------------------------------------------------------

def test_shape_errors_name_expected_shape():
    K = torch.eye(3)[None]
    with pytest.raises(ValueError, match=r"\(B, 6\)"):
        G.pose_vec2mat(torch.zeros(1, 7))
    with pytest.raises(ValueError, match=r"\(B, 3, 4\)"):
        G.to_homogeneous(torch.zeros(1, 4, 4))
    with pytest.raises(ValueError, match=r"\(B, 1, H, W\)"):
        G.backproject(torch.ones(1, 2, 4, 4), K)
    with pytest.raises(ValueError, match=r"\(B, 3, 3\)"):
        G.backproject(torch.ones(1, 1, 4, 4), torch.eye(4)[None])
    with pytest.raises(ValueError, match=r"\(B, 3, H, W\)"):
        G.project(torch.ones(1, 4, 4, 4), K)
    with pytest.raises(ValueError, match=r"\(B, C, 4, 4\)"):
        G.inverse_warp(torch.ones(1, 3, 5, 4), torch.ones(1, 1, 4, 4), torch.zeros(1, 6), K)
    with pytest.raises(ValueError, match=r"\(B, 6\)"):
        G.inverse_warp(torch.ones(1, 3, 4, 4), torch.ones(1, 1, 4, 4), torch.zeros(6), K)
    with pytest.raises(ValueError, match="padding_mode"):
        G.inverse_warp(torch.ones(1, 3, 4, 4), torch.ones(1, 1, 4, 4), torch.zeros(1, 6), K, padding_mode="reflect")
    with pytest.raises(ValueError, match=r"\(B, H', W', 2\)"):
        G.sample(torch.ones(1, 3, 4, 4), torch.zeros(1, 4, 4, 3))
    with pytest.raises(ValueError, match=r"\(B, C, H, W\)"):
        L.photometric_error(torch.ones(1, 3, 4, 4), torch.ones(1, 3, 4, 5))
    with pytest.raises(ValueError, match=r"\(B, 1, H, W\)"):
        L.geometry_consistency(torch.ones(1, 2, 4, 4), torch.ones(1, 2, 4, 4))
    with pytest.raises(ValueError, match=r"\(B, 1, H, W\)"):
        L.edge_aware_smoothness(torch.ones(1, 3, 4, 4), torch.ones(1, 3, 4, 4))
    with pytest.raises(ValueError, match=r"\(B, 3, 3, H, W\)"):
        L.snippet_loss(torch.ones(1, 2, 3, 4, 4), torch.ones(1, 3, 1, 4, 4), torch.zeros(1, 2, 6), K,
                       poses_inv=torch.zeros(1, 2, 6))
    with pytest.raises(ValueError, match=r"\(B, 3, 1, 4, 4\)"):
        L.snippet_loss(torch.ones(1, 3, 3, 4, 4), torch.ones(1, 3, 4, 4), torch.zeros(1, 2, 6), K,
                       poses_inv=torch.zeros(1, 2, 6))
    with pytest.raises(ValueError, match=r"\(B, 2, 6\)"):
        L.snippet_loss(torch.ones(1, 3, 3, 4, 4), torch.ones(1, 3, 1, 4, 4), torch.zeros(1, 6), K,
                       poses_inv=torch.zeros(1, 2, 6))


def test_still_share_applies_from_its_iteration():
    from orbsfm.errors import InvalidValueError
    from orbsfm.models.loss_options import LossOptions

    lo = LossOptions(still_share=0.4, still_share_from=300)
    assert lo.pair_options(299)["still_share"] == 0 and lo.pair_options(300)["still_share"] == 0.4
    assert lo.pair_options()["still_share"] == 0.4 and "still_share_from" not in lo.pair_options()
    # every key pair_options gives is one of pair_loss's keywords:
    assert set(lo.pair_options()) <= set(inspect.signature(L.pair_loss).parameters)
    with pytest.raises(InvalidValueError, match="still_share_from"):
        LossOptions(still_share_from=-1)


# 4. the arc prior --------------------------------------------------------------------------------

def _arc_pose(angles: tuple[float, float, float], length: float) -> torch.Tensor:
    """The pose vector of a camera that moves ``length`` along a circular arc turning by the
    Euler ``angles`` (rx, ry, rz): the chord is the forward axis turned by half the rotation,
    exactly for a turn about one axis."""
    r = torch.tensor([angles], dtype=torch.float64)
    T = torch.eye(4, dtype=torch.float64)[None].clone()
    T[:, :3, :3] = G.euler2mat(r)
    T[:, :3, 3] = length * G.euler2mat(r / 2)[:, :, 2]
    return G.mat2pose_vec(T)


def test_arc_prior_is_zero_on_arcs_either_way_and_counts_the_share_that_leaves_them():
    arcs = [_arc_pose(a, s) for a, s in (((0, 0.3, 0), 2.0), ((0.05, 0, 0), 0.7), ((0, -0.02, 0), -1.3))]
    # the camera-to-camera transform and its inverse are both on their arcs: either order of a pair
    inverses = [G.mat2pose_vec(torch.linalg.inv(G.to_homogeneous(G.pose_vec2mat(p)))) for p in arcs]
    assert float(L.arc_prior(torch.cat(arcs + inverses))) < 1e-28
    # a translation square to the chord costs 1; at 45 degrees to it, 1/2; whatever its length
    assert float(L.arc_prior(torch.tensor([[3.0, 0, 0, 0, 0, 0]]))) == pytest.approx(1.0)
    assert float(L.arc_prior(torch.tensor([[0.0, 1.0, 1.0, 0, 0, 0], [0, 5.0, 5.0, 0, 0, 0]]))) == pytest.approx(0.5)
    # the mean square across the line over the mean |t|^2: a long pair weighs more than a short one
    two = torch.tensor([[1.0, 0, 0, 0, 0, 0], [0, 0, 3.0, 0, 0, 0]])
    assert float(L.arc_prior(two)) == pytest.approx(1.0 / 10.0)
    # the prior turns each translation, never the rotation, nor a length: every pose's gradient
    # is square to its translation (shrinking them all together would otherwise pay)
    p = torch.tensor([[0.2, 0.1, 1.0, 0.01, 0.05, -0.02], [1e-4, 0, 1e-4, 0, 0, 0], [0, -2.0, 0.5, 0, 0.1, 0]],
                     dtype=torch.float64, requires_grad=True)
    L.arc_prior(p).backward()
    assert torch.all(p.grad[:, 3:] == 0) and torch.all(p.grad[:, :3].abs().sum(1) > 0)
    assert torch.allclose((p.grad[:, :3] * p[:, :3]).sum(1), torch.zeros(3, dtype=torch.float64), atol=1e-15)
    # and the weights follow |t|^2: the nearly still pose gets a gradient of the order of its length
    assert float(p.grad[1, :3].norm()) < 1e-3 * float(p.grad[2, :3].norm())
    assert float(L.arc_prior(torch.zeros(2, 6))) == 0.0  # a still camera: nothing to leave
    with pytest.raises(ValueError, match=r"\(N, 6\)"):
        L.arc_prior(torch.zeros(2, 7))


@pytest.mark.parametrize("effects", [False, True])
def test_the_worlds_true_motion_keeps_to_its_arcs_and_a_lean_into_the_turns_does_not(effects):
    """The synthetic world's vehicle steers along its path (orbsfm.synth): its true frame-to-frame
    poses lie on arcs, up to the body's pitch, roll and heave when those are on. Turning each
    translation by half its rotation more (the lean of the learned PoseNets, one chord's worth)
    costs several times that floor."""
    from pathlib import Path

    import yaml

    from orbsfm.synth import layouts
    from orbsfm.synth.effects import Effects

    kw = {"effects": Effects(**yaml.safe_load((Path(__file__).parents[1] / "config" / "effects.yaml").open())["synthetic"]["effects"])} if effects else {}
    T = layouts.camera_poses_odometry(layouts.make_drive(seed=7001, frames=100, **kw))
    rel = torch.from_numpy(np.stack([np.linalg.inv(T[i + 1]) @ T[i] for i in range(len(T) - 1)]))
    truth = G.mat2pose_vec(rel)
    lean = truth.clone()
    lean[:, :3] = (G.euler2mat(truth[:, 3:] / 2) @ truth[:, :3, None])[..., 0]
    floor, leaning = float(L.arc_prior(truth)), float(L.arc_prior(lean))
    assert floor < (2e-4 if effects else 1e-7)
    assert leaning > 2.5 * floor and leaning > 2e-4
