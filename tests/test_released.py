"""The authors' released checkpoints: state dicts with the released code's names
and shapes (the SG-VO fork of PeaceNeil/ORB-SfMLearner, SC-SfMLearner lineage)
load into this project's models and compute the same function."""

from __future__ import annotations

import pytest
import torch
import torchvision

from orbsfm.cli.main import main
from orbsfm.models.released import convert_depth, convert_pose, import_released

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _resnet18_keys(prefix: str, in_channels: int) -> dict[str, torch.Tensor]:
    """A torchvision ResNet-18 state dict (fc included, as the released encoders keep it)."""
    g = torch.Generator().manual_seed(len(prefix) + in_channels)
    out = {}
    for k, v in torchvision.models.resnet18(weights=None).state_dict().items():
        shape = (64, in_channels, 7, 7) if k == "conv1.weight" else v.shape
        out[prefix + k] = torch.randn(shape, generator=g) if v.is_floating_point() else v.clone()
    return out


def _released_attention_pose() -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    r = lambda *s: torch.randn(*s, generator=g) * 0.05
    sd = {**_resnet18_keys("encoder_rgb.encoder.", 6), **_resnet18_keys("encoder_orb.encoder.", 66)}
    for name, shape in (("proj_in_q", (128, 512, 1, 1)), ("proj_in_kv", (128, 512, 1, 1)), ("Wq", (128, 128)),
                        ("Wk", (128, 128)), ("Wv", (128, 128)), ("proj_out", (512, 128, 1, 1))):
        sd[f"crossAttention.{name}.weight"], sd[f"crossAttention.{name}.bias"] = r(*shape), r(shape[0])
    for i, shape in enumerate([(256, 512, 1, 1), (256, 512, 3, 3), (256, 256, 3, 3), (6, 256, 1, 1)]):
        sd[f"decoder.net.{i}.weight"], sd[f"decoder.net.{i}.bias"] = r(*shape), r(shape[0])
    return sd


def _released_disp(depth: int) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(1)
    net = getattr(torchvision.models, f"resnet{depth}")(weights=None)
    sd = {"encoder.encoder." + k: v for k, v in net.state_dict().items()}
    enc = [64, 64, 128, 256, 512] if depth == 18 else [64, 256, 512, 1024, 2048]
    dec = [16, 32, 64, 128, 256]
    idx = 0
    for i in range(4, -1, -1):  # monodepth2's conv dict order: (upconv i 0), (upconv i 1), ..., then dispconv 0-3
        c_in = enc[-1] if i == 4 else dec[i + 1]
        for c in (c_in, dec[i] + (enc[i - 1] if i > 0 else 0)):
            sd[f"decoder.decoder.{idx}.conv.conv.weight"] = torch.randn(dec[i], c, 3, 3, generator=g) * 0.05
            sd[f"decoder.decoder.{idx}.conv.conv.bias"] = torch.randn(dec[i], generator=g) * 0.05
            idx += 1
    for s in range(4):
        sd[f"decoder.decoder.{10 + s}.conv.weight"] = torch.randn(1, dec[s], 3, 3, generator=g) * 0.05
        sd[f"decoder.decoder.{10 + s}.conv.bias"] = torch.randn(1, generator=g) * 0.05
    return sd


def test_released_attention_posenet_loads_and_shares_its_squeeze_conv():
    from orbsfm.models.pose import PoseNetAttention

    sd = _released_attention_pose()
    net = PoseNetAttention(shared_squeeze=True)
    net.load_state_dict(convert_pose(sd, "attention"), strict=True)  # every key, every shape
    assert torch.equal(net.attention.reduce_orb.weight, sd["crossAttention.proj_in_q.weight"])  # queries: ORB
    assert torch.equal(net.attention.reduce_rgb.weight, sd["crossAttention.proj_in_kv.weight"])
    assert torch.equal(net.orb_encoder.conv1.weight, sd["encoder_orb.encoder.conv1.weight"])
    assert len(net.decoder.squeeze) == 1 and torch.equal(net.decoder.squeeze[0].weight, sd["decoder.net.0.weight"])
    # this project's two-conv decoder takes the same weights copied into both convs
    two = PoseNetAttention()
    two.load_state_dict(convert_pose(sd, "attention", shared_squeeze=False), strict=True)
    for i in (0, 1):
        assert torch.equal(two.decoder.squeeze[i].weight, sd["decoder.net.0.weight"])
    # the released decoder by hand: one squeeze on both inputs, cat, three convs, 0.01 * mean
    f_rgb, f_att = torch.randn(2, 512, 2, 4), torch.randn(2, 512, 2, 4)
    conv = lambda x, i, pad: torch.nn.functional.conv2d(x, sd[f"decoder.net.{i}.weight"], sd[f"decoder.net.{i}.bias"],
                                                        padding=pad)
    x = torch.cat([conv(f_rgb, 0, 0).relu(), conv(f_att, 0, 0).relu()], 1)
    expected = 0.01 * conv(conv(conv(x, 1, 1).relu(), 2, 1).relu(), 3, 0).mean((2, 3))
    assert torch.allclose(net.decoder([f_rgb, f_att]), expected, atol=1e-6)
    assert torch.allclose(two.decoder([f_rgb, f_att]), expected, atol=1e-6)
    # one conv, one update: a step on the shared weights moves them by the sum of both inputs' gradients
    (net.decoder([f_rgb, f_att]).sum()).backward()
    (two.decoder([f_rgb, f_att]).sum()).backward()
    g_two = two.decoder.squeeze[0].weight.grad + two.decoder.squeeze[1].weight.grad
    assert torch.allclose(net.decoder.squeeze[0].weight.grad, g_two, rtol=1e-5, atol=1e-7)


def test_released_concat_posenet_gets_its_input_channels_reordered():
    from orbsfm.models.pose import PoseNetConcat

    sd = _resnet18_keys("encoder.encoder.", 72)
    for i, shape in enumerate([(256, 512, 1, 1), (256, 256, 3, 3), (256, 256, 3, 3), (6, 256, 1, 1)]):
        sd[f"decoder.net.{i}.weight"], sd[f"decoder.net.{i}.bias"] = torch.randn(*shape) * 0.05, torch.zeros(shape[0])
    net = PoseNetConcat()
    net.load_state_dict(convert_pose(sd, "concat"), strict=True)
    w, ours = sd["encoder.encoder.conv1.weight"], net.encoder.conv1.weight
    # released per frame [rgb, orb] -> ours [rgb_t, rgb_s, orb_t, orb_s]
    assert torch.equal(ours[:, 3:6], w[:, 36:39]) and torch.equal(ours[:, 6:39], w[:, 3:36])
    # so the same image pair gives the same first-layer response
    rgb_t, rgb_s, orb_t, orb_s = (torch.randn(1, c, 32, 32) for c in (3, 3, 33, 33))
    released_in = torch.cat([rgb_t, orb_t, rgb_s, orb_s], 1)
    ours_in = torch.cat([rgb_t, rgb_s, orb_t, orb_s], 1)
    assert torch.allclose(torch.nn.functional.conv2d(released_in, w, stride=2, padding=3),
                          net.encoder.conv1(ours_in), rtol=1e-4, atol=1e-3)


@pytest.mark.parametrize("depth", [18, 50])
def test_released_dispnet_loads_into_depthnet(depth):
    from orbsfm.models.depth import DepthNet

    sd = _released_disp(depth)
    net = DepthNet(depth)
    net.load_state_dict(convert_depth(sd), strict=True)
    assert torch.equal(net.decoder.upconv0[4].conv.conv.weight, sd["decoder.decoder.0.conv.conv.weight"])
    assert torch.equal(net.decoder.upconv1[0].conv.conv.weight, sd["decoder.decoder.9.conv.conv.weight"])
    assert torch.equal(net.decoder.dispconv[3].conv.weight, sd["decoder.decoder.13.conv.weight"])


def test_import_checkpoint_writes_a_run_that_inference_reads(tmp_path, capsys):
    from orbsfm.infer.trajectory import load_networks

    pose, disp = tmp_path / "exp_pose_checkpoint.pth.tar", tmp_path / "dispnet_checkpoint.pth.tar"
    torch.save({"epoch": 3, "state_dict": _released_attention_pose()}, pose)
    torch.save({"epoch": 3, "state_dict": {"module." + k: v for k, v in _released_disp(18).items()}}, disp)
    out = tmp_path / "models" / "released"
    assert main(["import-checkpoint", "--pose", str(pose), "--disp", str(disp), "--depth-encoder", "18",
                 "--out", str(out)]) == 0
    depth_net, pose_net, opt = load_networks(out / "checkpoint_best.pt")
    assert opt.posenet == "attention" and opt.depth_encoder == 18
    assert (opt.densify.flag_value, opt.densify.rounding, opt.densify.collisions) == (1 / 255, "trunc", "last")
    assert opt.pose_shared_squeeze and len(pose_net.decoder.squeeze) == 1  # the released structure
    from orbsfm.models.loss_options import RELEASED_LOSS
    assert opt.loss == RELEASED_LOSS and opt.flip_cx == "w-cx" and opt.depth_batches == "frame"
    assert torch.equal(pose_net.decoder.pose2.weight, _released_attention_pose()["decoder.net.3.weight"])
    assert "imported" in (out / "config.yaml").read_text()
    # a PoseNet checkpoint given as the DispNet: refused, naming the file
    assert main(["import-checkpoint", "--pose", str(pose), "--disp", str(pose), "--out", str(tmp_path / "x")]) == 2
    assert "exp_pose_checkpoint.pth.tar" in capsys.readouterr().err


def test_unknown_released_keys_are_named():
    with pytest.raises(KeyError, match="crossAttention.extra.weight"):
        convert_pose({"crossAttention.extra.weight": torch.zeros(1)}, "attention")
    from orbsfm.errors import InputError

    with pytest.raises(InputError, match="missing-pose.tar: checkpoint not found"):
        import_released("missing-pose.tar", "missing-disp.tar", "attention", 50)
