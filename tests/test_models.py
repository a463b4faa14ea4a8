"""orbsfm.models: shapes, ranges, input checks, ImageNet tiling, gradients, determinism.

Kept small for 2 CPU cores: full KITTI size (832x256) only for batch-1
forwards without gradients; backward passes at 128x64.
"""

from __future__ import annotations

import pytest
import torch

from orbsfm.models.depth import DepthNet
from orbsfm.models.encoders import resnet_encoder
from orbsfm.models.pose import (
    PoseDecoder,
    PoseNetAttention,
    PoseNetBaseline,
    PoseNetConcat,
    make_posenet,
)

torch.set_num_threads(2)

H, W = 256, 832  # KITTI training size


def _inputs(b: int, h: int, w: int, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return torch.randn(b, 6, h, w, generator=g), torch.rand(b, 66, h, w, generator=g)


@pytest.fixture(scope="module")
def posenets() -> dict[str, torch.nn.Module]:
    torch.manual_seed(0)
    return {kind: make_posenet(kind).eval() for kind in ("baseline", "concat", "attention")}


@pytest.fixture(scope="module")
def depth18() -> DepthNet:
    torch.manual_seed(0)
    return DepthNet(18).eval()


# ---------------------------------------------------------------- shapes

def test_factory_returns_the_named_classes(posenets):
    assert isinstance(posenets["baseline"], PoseNetBaseline)
    assert isinstance(posenets["concat"], PoseNetConcat)
    assert isinstance(posenets["attention"], PoseNetAttention)
    with pytest.raises(ValueError, match="attention"):
        make_posenet("transformer")


@pytest.mark.parametrize("kind", ["baseline", "concat", "attention"])
def test_posenet_output_shape_at_kitti_size(posenets, kind):
    rgb, orb = _inputs(1, H, W)
    with torch.no_grad():
        pose = posenets[kind](rgb, orb)
    assert pose.shape == (1, 6)
    assert torch.isfinite(pose).all()


def test_attention_weights_shape_and_rows_sum_to_one(posenets):
    rgb, orb = _inputs(1, H, W)
    with torch.no_grad():
        pose, weights = posenets["attention"](rgb, orb, return_attention=True)
    assert pose.shape == (1, 6)
    assert weights.shape == (1, 8, 208, 208)  # 8 heads, (256/32) * (832/32) tokens
    assert (weights >= 0).all()
    torch.testing.assert_close(weights.sum(-1), torch.ones(1, 8, 208), atol=1e-5, rtol=0)


def test_depthnet18_scales_and_range_at_kitti_size(depth18):
    x = torch.randn(1, 3, H, W)
    with torch.no_grad():
        disps = depth18(x, all_scales=True)
        full = depth18(x)
    assert [tuple(d.shape) for d in disps] == [(1, 1, H >> s, W >> s) for s in range(4)]
    assert torch.equal(full, disps[0])
    for d in disps:
        assert d.min() > 0.01 and d.max() < 10.01


def test_depthnet50_small():
    torch.manual_seed(0)
    net = DepthNet(50).eval()
    assert net.encoder.num_ch_enc == [64, 256, 512, 1024, 2048]
    with torch.no_grad():
        disp = net(torch.randn(1, 3, 128, 256))
    assert disp.shape == (1, 1, 128, 256)
    assert disp.min() > 0.01 and disp.max() < 10.01


def test_encoder_feature_pyramid():
    enc = resnet_encoder(18, 3).eval()
    assert enc.num_ch_enc == [64, 64, 128, 256, 512]
    with torch.no_grad():
        feats = enc(torch.randn(1, 3, 64, 128))
    assert [tuple(f.shape) for f in feats] == [
        (1, 64, 32, 64), (1, 64, 16, 32), (1, 128, 8, 16), (1, 256, 4, 8), (1, 512, 2, 4)
    ]


# ---------------------------------------------------------------- input checks

def test_depthnet_rejects_bad_shapes(depth18):
    with pytest.raises(ValueError, match=r"\(B, 3, H, W\).*multiples of 32"):
        depth18(torch.zeros(1, 3, 250, 832))
    with pytest.raises(ValueError, match=r"multiples of 32, at least 64, got \(1, 3, 32, 96\)"):
        depth18(torch.zeros(1, 3, 32, 96))  # a 1-pixel-high 1/32 scale: reflection padding would fail inside
    assert depth18(torch.zeros(1, 3, 64, 64)).shape == (1, 1, 64, 64)
    with pytest.raises(ValueError, match=r"\(B, 3, H, W\)"):
        depth18(torch.zeros(1, 4, 256, 832))
    with pytest.raises(ValueError, match=r"\(B, 3, H, W\)"):
        depth18(torch.zeros(3, 256, 832))
    with pytest.raises(ValueError, match="18 or 50"):
        DepthNet(34)


@pytest.mark.parametrize("kind", ["baseline", "concat", "attention"])
def test_posenets_reject_bad_rgb(posenets, kind):
    _, orb = _inputs(1, 64, 64)
    with pytest.raises(ValueError, match=r"rgb_pair: \(B, 6, H, W\)"):
        posenets[kind](torch.zeros(1, 3, 64, 64), orb)


@pytest.mark.parametrize("kind", ["concat", "attention"])
def test_posenets_reject_bad_orb(posenets, kind):
    rgb, _ = _inputs(1, 64, 64)
    with pytest.raises(ValueError, match=r"orb_pair: \(B, 66, H, W\)"):
        posenets[kind](rgb, torch.zeros(1, 33, 64, 64))
    with pytest.raises(ValueError, match="same B, H, W"):
        posenets[kind](rgb, torch.zeros(1, 66, 64, 96))


def test_encoder_and_decoder_reject_bad_shapes():
    with pytest.raises(ValueError, match=r"\(B, 66, H, W\)"):
        resnet_encoder(18, 66)(torch.zeros(1, 6, 64, 64))
    dec = PoseDecoder(num_inputs=2)
    with pytest.raises(ValueError, match="2 feature maps"):
        dec([torch.zeros(1, 512, 2, 2)])
    with pytest.raises(ValueError, match=r"\(B, 512, h, w\)"):
        dec([torch.zeros(1, 512, 2, 2), torch.zeros(1, 256, 2, 2)])


# ---------------------------------------------------------------- ImageNet init

@pytest.fixture(scope="module")
def fake_imagenet(tmp_path_factory):
    """A torchvision ResNet-18 state dict from a fixed seed, saved like the real file."""
    import torchvision

    torch.manual_seed(1234)
    state = torchvision.models.resnet18(weights=None).state_dict()
    path = tmp_path_factory.mktemp("weights") / "resnet18_fake_imagenet.pth"
    torch.save(state, path)
    return path, state


@pytest.mark.parametrize("in_channels, divisor", [(3, 1), (6, 2), (66, 22)])
def test_first_conv_is_tiled_and_divided(fake_imagenet, in_channels, divisor):
    path, state = fake_imagenet
    enc = resnet_encoder(18, in_channels, pretrained_path=path)
    rgb = state["conv1.weight"]
    expected = torch.cat([rgb] * (in_channels // 3), dim=1) / divisor
    assert enc.conv1.weight.shape == (64, in_channels, 7, 7)
    assert torch.equal(enc.conv1.weight.detach(), expected)
    loaded = enc.state_dict()
    others = [k for k in loaded if k != "conv1.weight"]
    assert len(others) == len(state) - 3  # all but conv1.weight, fc.weight, fc.bias
    for key in others:
        assert torch.equal(loaded[key], state[key]), key


def test_posenets_and_depthnet_load_the_file(fake_imagenet):
    path, state = fake_imagenet
    rgb = state["conv1.weight"]
    att = make_posenet("attention", pretrained_path=path)
    assert torch.equal(att.rgb_encoder.conv1.weight.detach(), torch.cat([rgb] * 2, 1) / 2)
    assert torch.equal(att.orb_encoder.conv1.weight.detach(), torch.cat([rgb] * 22, 1) / 22)
    assert torch.equal(att.orb_encoder.layer4[1].conv2.weight.detach(), state["layer4.1.conv2.weight"])
    concat = make_posenet("concat", pretrained_path=path)
    assert torch.equal(concat.encoder.conv1.weight.detach(), torch.cat([rgb] * 24, 1) / 24)
    depth = DepthNet(18, pretrained_path=path)
    assert torch.equal(depth.encoder.conv1.weight.detach(), rgb)


def test_old_files_without_batch_counters_load_and_wrong_depth_fails(fake_imagenet, tmp_path):
    path, state = fake_imagenet
    old = {k: v for k, v in state.items() if not k.endswith("num_batches_tracked")}
    old_path = tmp_path / "old.pth"
    torch.save(old, old_path)
    enc = resnet_encoder(18, 6, pretrained_path=old_path)
    assert torch.equal(enc.bn1.running_var, state["bn1.running_var"])
    with pytest.raises(ValueError, match="ResNet-50"):
        resnet_encoder(50, 3, pretrained_path=path)


# ---------------------------------------------------------------- decoder arithmetic

def test_pose_decoder_is_a_hundredth_of_the_last_conv_mean():
    torch.manual_seed(0)
    dec = PoseDecoder(num_inputs=2)
    feats = [torch.randn(2, 512, 8, 26), torch.randn(2, 512, 8, 26)]
    # exact: zero every weight/bias, then the last conv is its bias everywhere
    with torch.no_grad():
        for p in dec.parameters():
            p.zero_()
        dec.pose2.bias.copy_(torch.tensor([1.0, 2.0, 3.0, -4.0, 5.0, -6.0]))
        out = dec(feats)
    expected = 0.01 * torch.tensor([1.0, 2.0, 3.0, -4.0, 5.0, -6.0])
    assert torch.equal(out, expected.expand(2, 6))
    # random weights: 0.01 * spatial mean of what the last conv produced
    dec = PoseDecoder(num_inputs=1)
    seen = {}
    dec.pose2.register_forward_hook(lambda m, i, o: seen.update(out=o))
    with torch.no_grad():
        out = dec(feats[:1])
    assert seen["out"].shape == (2, 6, 8, 26)
    torch.testing.assert_close(out, 0.01 * seen["out"].mean(dim=(2, 3)), rtol=0, atol=0)


# ---------------------------------------------------------------- gradients, determinism

def _assert_every_parameter_has_grad(net: torch.nn.Module) -> None:
    missing = [name for name, p in net.named_parameters() if p.grad is None]
    assert not missing, f"no gradient reached {missing}"


def test_gradients_reach_every_parameter_of_posenet_attention():
    torch.manual_seed(0)
    net = PoseNetAttention().train()
    rgb, orb = _inputs(2, 64, 128)
    pose, weights = net(rgb, orb, return_attention=True)
    assert weights.shape == (2, 8, 8, 8)
    pose.square().sum().backward()
    _assert_every_parameter_has_grad(net)


@pytest.mark.parametrize("depth", [18, 50])
def test_gradients_reach_every_parameter_of_depthnet(depth):
    torch.manual_seed(0)
    net = DepthNet(depth).train()
    disps = net(torch.randn(2, 3, 64, 128), all_scales=True)
    sum(d.mean() for d in disps).backward()
    _assert_every_parameter_has_grad(net)


@pytest.mark.parametrize("kind", ["baseline", "concat", "attention"])
def test_eval_mode_is_deterministic(posenets, kind):
    rgb, orb = _inputs(1, 64, 128, seed=3)
    with torch.no_grad():
        a = posenets[kind](rgb, orb)
        b = posenets[kind](rgb.clone(), orb.clone())
    assert torch.equal(a, b)


def test_depthnet_eval_mode_is_deterministic(depth18):
    x = torch.randn(1, 3, 64, 128)
    with torch.no_grad():
        assert torch.equal(depth18(x), depth18(x.clone()))


# ------------------------------------------------- the synthetic default's options

def test_width_scales_every_channel_count_and_keeps_torchvision_names():
    full, quarter = resnet_encoder(18, 6), resnet_encoder(18, 6, width=0.25)
    assert full.num_ch_enc == [64, 64, 128, 256, 512]
    assert quarter.num_ch_enc == [16, 16, 32, 64, 128]
    assert [k for k in quarter.state_dict()] == [k for k in full.state_dict()]
    feats = quarter(torch.randn(2, 6, 64, 128))
    assert [tuple(f.shape[1:]) for f in feats] == [(16, 32, 64), (16, 16, 32), (32, 8, 16), (64, 4, 8), (128, 2, 4)]
    n_full = sum(p.numel() for p in full.parameters())
    n_quarter = sum(p.numel() for p in quarter.parameters())
    assert 14 < n_full / n_quarter < 17  # conv weights scale with width^2 (the 6-channel conv1 with width)
    depth = DepthNet(18, width=0.25)
    assert depth.decoder.num_ch_dec == [4, 8, 16, 32, 64]
    assert depth(torch.randn(1, 3, 64, 128)).shape == (1, 1, 64, 128)
    with pytest.raises(ValueError, match="width"):
        resnet_encoder(50, 3, width=0.5)
    with pytest.raises(ValueError, match="width"):
        resnet_encoder(18, 3, width=0.3)  # 64 * 0.3 is not whole


@pytest.mark.parametrize("kind", ["baseline", "concat", "attention"])
def test_antisymmetric_posenet_negates_for_swapped_frames_and_is_still_for_equal_ones(kind):
    torch.manual_seed(0)
    net = make_posenet(kind, width=0.25, antisymmetric=True).eval()
    rgb, orb = _inputs(2, 64, 128)
    swap = lambda x: torch.cat([x[:, x.shape[1] // 2:], x[:, : x.shape[1] // 2]], 1)
    with torch.no_grad():
        fwd, rev = net(rgb, orb), net(swap(rgb), swap(orb))
        still = net(torch.cat([rgb[:, :3]] * 2, 1), torch.cat([orb[:, :33]] * 2, 1))
    assert fwd.abs().max() > 1e-6
    torch.testing.assert_close(rev, -fwd, rtol=0, atol=1e-7)
    assert still.abs().max() <= 1e-7
    plain = make_posenet(kind, width=0.25).eval()
    plain.load_state_dict(net.state_dict())  # the option adds no parameters
    with torch.no_grad():
        assert not torch.allclose(plain(rgb, orb), fwd)


def test_pose_scale_multiplies_translation_and_rotation_apart():
    torch.manual_seed(0)
    a = make_posenet("baseline", width=0.25).eval()
    b = make_posenet("baseline", width=0.25, scale=(0.05, 0.1)).eval()
    b.load_state_dict(a.state_dict())
    rgb, _ = _inputs(2, 64, 128)
    with torch.no_grad():
        pa, pb = a(rgb), b(rgb)
    torch.testing.assert_close(pb[:, :3], 5 * pa[:, :3])
    torch.testing.assert_close(pb[:, 3:], 10 * pa[:, 3:])


@pytest.mark.parametrize("kind", ["baseline", "attention"])
def test_mirror_posenet_gives_the_mirrored_motion_for_mirrored_frames(kind):
    torch.manual_seed(0)
    net = make_posenet(kind, width=0.25, mirror=True, antisymmetric=True).eval()
    rgb, orb = _inputs(2, 64, 128)
    with torch.no_grad():
        plain, mirrored = net(rgb, orb), net(rgb.flip(-1), orb.flip(-1))
    signs = torch.tensor([-1.0, 1.0, 1.0, 1.0, -1.0, -1.0])
    torch.testing.assert_close(mirrored, plain * signs, rtol=0, atol=1e-7)
    # a left-right symmetric pair (the same picture mirrored into itself) moves straight
    sym = torch.cat([rgb[:, :, :, :64], rgb[:, :, :, :64].flip(-1)], -1)
    sym_orb = torch.cat([orb[:, :, :, :64], orb[:, :, :, :64].flip(-1)], -1)
    with torch.no_grad():
        straight = net(sym, sym_orb)
    assert straight[:, [0, 4, 5]].abs().max() <= 1e-7


def _sparse_orb(b: int, h: int, w: int, n: int, seed: int = 0) -> torch.Tensor:
    """(b, 66, h, w) maps shaped like densified ORB: flag 1 and 32 bytes at n pixels a frame, corners included."""
    g = torch.Generator().manual_seed(seed)
    orb = torch.zeros(b, 66, h, w)
    for i in range(b):
        for c in (0, 33):
            ys = torch.cat([torch.tensor([0, 0, h - 1, h - 1]), torch.randint(0, h, (n,), generator=g)])
            xs = torch.cat([torch.tensor([0, w - 1, 0, w - 1]), torch.randint(0, w, (n,), generator=g)])
            orb[i, c, ys, xs] = 1.0
            orb[i, c + 1: c + 33, ys, xs] = torch.randint(0, 256, (32, len(ys)), generator=g).float() / 255
    return orb


@pytest.mark.parametrize("dense, flags, stride, size", [
    (6, (6, 39), 2, (64, 128)), (0, (0, 33), 2, (63, 97)), (6, None, 1, (32, 40)), (0, None, 3, (50, 61))])
def test_sparse_input_conv_equals_the_dense_conv_and_its_weight_gradient(dense, flags, stride, size):
    from orbsfm.models.encoders import SparseInputConv2d

    torch.manual_seed(0)
    h, w = size
    x = torch.cat([torch.randn(3, dense, h, w), _sparse_orb(3, h, w, 40)], 1)
    conv = SparseInputConv2d(dense + 66, 8, 7, stride=stride, padding=3, bias=True, dense_channels=dense,
                             flag_channels=flags)
    reference = torch.nn.functional.conv2d(x, conv.weight, conv.bias, stride, 3)
    out = conv(x)
    assert out.shape == reference.shape
    torch.testing.assert_close(out, reference, rtol=1e-5, atol=1e-5)
    (g_sparse,) = torch.autograd.grad((out * reference.detach()).sum(), conv.weight)
    (g_dense,) = torch.autograd.grad((reference * reference.detach()).sum(), conv.weight)
    torch.testing.assert_close(g_sparse, g_dense, rtol=1e-4, atol=1e-3)


def test_sparse_input_conv_takes_the_dense_path_for_dense_input_and_checks_its_channels():
    from orbsfm.models.encoders import SparseInputConv2d

    conv = SparseInputConv2d(66, 4, 3, padding=1, dense_channels=0)
    x = torch.rand(2, 66, 16, 16)  # every pixel non-zero: above max_density
    torch.testing.assert_close(conv(x), torch.nn.functional.conv2d(x, conv.weight, conv.bias, 1, 1))
    with pytest.raises(ValueError, match="flag_channels"):
        SparseInputConv2d(72, 4, 3, dense_channels=6, flag_channels=(0,))
    with pytest.raises(RuntimeError):
        conv(torch.zeros(2, 6, 16, 16))


@pytest.mark.parametrize("kind", ["concat", "attention"])
def test_orb_posenets_read_only_the_keypoints_and_give_the_dense_result(kind):
    from orbsfm.models.encoders import SparseInputConv2d

    torch.manual_seed(0)
    net = make_posenet(kind, width=0.25, antisymmetric=True, mirror=True).eval()
    sparse_convs = [m for m in net.modules() if isinstance(m, SparseInputConv2d)]
    assert len(sparse_convs) == 1
    rgb, orb = torch.randn(2, 6, 64, 128), _sparse_orb(2, 64, 128, 150)
    with torch.no_grad():
        sparse = net(rgb, orb)
        sparse_convs[0].max_density = -1.0  # force the dense convolution
        dense = net(rgb, orb)
    torch.testing.assert_close(sparse, dense, rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("dense, flags, swap, mirror", [
    (0, (0, 33), True, True), (6, (6, 39), True, True), (0, (0, 33), False, True), (6, (6, 39), True, False)])
def test_keypoint_map_variants_equal_the_dense_variants_to_the_bit(dense, flags, swap, mirror):
    """The swapped and mirrored pairs built at the keypoints give the convolution, and its
    weight gradient, that the dense variants give: the same numbers, not close ones."""
    from orbsfm.models.encoders import KeypointMaps, SparseInputConv2d
    from orbsfm.models.pose import _swap_index, _variants

    torch.manual_seed(1)
    h, w = 63, 97
    x = torch.cat([torch.randn(3, dense, h, w), _sparse_orb(3, h, w, 40)], 1)
    conv = SparseInputConv2d(dense + 66, 8, 7, stride=2, padding=3, bias=True, dense_channels=dense,
                             flag_channels=flags)
    order = _swap_index(*((dense, 66) if dense else (66,))) if swap else None
    maps = _variants(conv.sparse_input(x), order, mirror)
    assert isinstance(maps, KeypointMaps) and maps.shape == (3 * (1 + swap) * (1 + mirror), dense + 66, h, w)
    from_dense = conv(_variants(x, order, mirror))  # the dense variants, found sparse by the conv itself
    from_keypoints = conv(maps)
    assert torch.equal(from_keypoints, from_dense)
    (g_k,) = torch.autograd.grad(from_keypoints.square().sum(), conv.weight)
    (g_d,) = torch.autograd.grad(from_dense.square().sum(), conv.weight)
    assert torch.equal(g_k, g_d)


@pytest.mark.parametrize("kind", ["concat", "attention"])
def test_orb_posenets_through_keypoint_maps_equal_the_dense_variants_to_the_bit(kind, monkeypatch):
    from orbsfm.models.encoders import KeypointMaps

    torch.manual_seed(0)
    net = make_posenet(kind, width=0.25, antisymmetric=True, mirror=True)
    rgb, orb = torch.randn(2, 6, 64, 128), _sparse_orb(2, 64, 128, 150)
    new = net.forward_and_reverse(rgb, orb)
    grads_new = torch.autograd.grad(sum(p.square().sum() for p in new), list(net.parameters()))
    inputs = net._inputs(rgb, orb)
    assert sum(isinstance(x, KeypointMaps) for x, _ in inputs) == 1
    # the previous path: variants written densely, the keypoints found in them by the conv
    dense = [(torch.cat([rgb, orb], 1), (6, 66))] if kind == "concat" else [(rgb, (6,)), (orb, (66,))]
    monkeypatch.setattr(type(net), "_inputs", lambda self, rgb_pair, orb_pair: dense)
    old = net.forward_and_reverse(rgb, orb)
    grads_old = torch.autograd.grad(sum(p.square().sum() for p in old), list(net.parameters()))
    assert all(torch.equal(a, b) for a, b in zip(new, old))
    assert all(torch.equal(a, b) for a, b in zip(grads_new, grads_old))


def test_the_narrow_resnet_is_torchvisions_block_for_block_to_the_bit(monkeypatch):
    """Our BasicBlock against torchvision's in the same stack: the same seeded weights, the same
    outputs and gradients (so the synthetic default's runs need no torchvision import)."""
    import torchvision.models.resnet as tv

    import orbsfm.models.encoders as enc

    def built(seed):
        torch.manual_seed(seed)
        net = enc.ResNetEncoder(18, 6, width=0.25)
        x = torch.randn(2, 6, 64, 128, requires_grad=True)
        out = net(x)
        sum(o.square().mean() for o in out).backward()
        return net, out, x.grad

    ours, out_ours, grad_ours = built(3)
    monkeypatch.setattr(enc, "BasicBlock", tv.BasicBlock)
    ref, out_ref, grad_ref = built(3)
    assert type(ref.layer2[0]) is tv.BasicBlock and type(ours.layer2[0]) is not tv.BasicBlock
    a, b = ours.state_dict(), ref.state_dict()
    assert list(a) == list(b) and all(torch.equal(a[k], b[k]) for k in a)
    assert all(torch.equal(p, q) for p, q in zip(out_ours, out_ref))
    assert torch.equal(grad_ours, grad_ref)
    assert all(torch.equal(p.grad, q.grad) for p, q in zip(ours.parameters(), ref.parameters()))


def test_the_synthetic_defaults_networks_are_built_without_importing_torchvision():
    import subprocess
    import sys
    from pathlib import Path

    code = ("import sys; from orbsfm.models.build import build_networks; from orbsfm.train.options import RunOptions; "
            "build_networks(RunOptions(posenet='attention', depth_encoder=18, depth_width=0.25, pose_width=0.25)); "
            "print('torchvision' in sys.modules, 'torch._dynamo' in sys.modules)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1], check=True)
    assert res.stdout.split() == ["False", "False"]
