"""Inference and selective online adaptation on a small synthetic fog sequence."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
import torch

from orbsfm.adapt.soa import SoaOptions, adapt_sequence
from orbsfm.cli.main import main
from orbsfm.data.snippets import SnippetDataset
from orbsfm.infer.trajectory import load_networks
from orbsfm.io.poses import read_pose_file
from orbsfm.io import vkitti2
from orbsfm.orb.extract import extract_sequence
from orbsfm.orb.params import OrbParams
from orbsfm.prepare.stage import prepare_sequence
from orbsfm.train.checkpoint import load_checkpoint
from orbsfm.train.options import RunOptions
from orbsfm.train.trainer import Trainer

SIZE = (128, 64)
FRAMES = 8


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """An 8-frame vKITTI2 scene under clone and fog (rendered at 416x128), its stores,
    and a checkpoint trained 10 iterations on the clone condition."""
    from orbsfm.synth import layouts

    root = tmp_path_factory.mktemp("soa")
    layouts.write_vkitti2_scene(root / "vkitti2" / "Scene01", layouts.make_drive(21, FRAMES, stops=False),
                                ["clone", "fog"], size=(416, 128))
    out = {}
    for cond in ("clone", "fog"):
        p, o = root / f"{cond}.zarr", root / f"{cond}_orb.zarr"
        prepare_sequence(vkitti2.read_scene(root / "vkitti2", "01", cond), p, SIZE, progress=False)
        extract_sequence(p, o, OrbParams(nlevels=3), progress=False)
        out[cond] = (p, o)
    # quarter-width networks at the synthetic default's learning rate, as the default trains
    # (SOA steps 4x cheaper than at full width)
    opt = RunOptions.from_mapping(dict(posenet="attention", depth_encoder=18, depth_width=0.25, pose_width=0.25,
                                       lr=1e-3, iterations=10, batch_size=2, num_workers=0, checkpoint_every=10,
                                       seed=0))
    tr = Trainer(opt, SnippetDataset([out["clone"][0]], [out["clone"][1]]), None, root / "model", device="cpu")
    tr.train(progress=False)
    tr.save_checkpoint("best")
    out["checkpoint"] = root / "model" / "checkpoint_best.pt"
    out["root"] = root
    return out


def _run(scene, options: SoaOptions, cond: str = "fog"):
    depth_net, pose_net, _ = load_networks(scene["checkpoint"])
    p, o = scene[cond]
    return adapt_sequence(depth_net, pose_net, SnippetDataset([p], [o], length=options.snippet_length), options)


@pytest.fixture(scope="module")
def fog_runs(scene):
    """SOA records on fog: k = 0 (the trained weights only look) and the paper's k = 2."""
    return {k: _run(scene, SoaOptions(iterations=k))[1] for k in (0, 2)}


def test_selected_loss_is_never_above_the_first_pass(fog_runs):
    rec = fog_runs[2]
    adapted = rec.adapted
    assert adapted.sum() == FRAMES - 2 and not adapted[-1]  # the last L-2 = 1 pair has no snippet
    sel = rec.losses[adapted, rec.selected[adapted]]
    assert (sel <= rec.losses[adapted, 0]).all()
    assert (sel == rec.losses[adapted].min(1)).all()
    # some steps help and are kept (the pass is not always the first)
    assert (rec.selected[adapted] > 0).any()


def test_without_selection_the_last_pass_is_kept(scene):
    _, rec = _run(scene, SoaOptions(iterations=1, selective=False))
    assert (rec.selected[rec.adapted] == 1).all()


def test_soa_lowers_the_self_supervised_loss_on_fog(fog_runs):
    """Mean selection loss over the fog sequence's snippets: trained weights
    only looking (k = 0) against SOA at the paper's k = 2."""
    frozen, rec = fog_runs[0], fog_runs[2]
    assert frozen.losses.shape[1] == 1 and rec.losses.shape[1] == 3
    base = frozen.losses[frozen.adapted, 0].mean()
    soa = rec.losses[rec.adapted, rec.selected[rec.adapted]].mean()
    assert soa < 0.97 * base, (soa, base)


@pytest.mark.parametrize("adapt, attention_moves", [("decoders", False), ("except_encoders", True)])
def test_decoders_only_leaves_the_encoders_and_the_attention_untouched(scene, adapt, attention_moves):
    # "decoders" is the released --part (names holding "decoder"); "except_encoders" adapts the attention too
    depth_net, pose_net, _ = load_networks(scene["checkpoint"])
    before = {k: v.clone() for k, v in [*pose_net.state_dict().items(),
                                        *(("depth." + k, v) for k, v in depth_net.state_dict().items())]}
    p, o = scene["fog"]
    adapt_sequence(depth_net, pose_net, SnippetDataset([p], [o], length=3),
                   SoaOptions(iterations=1, adapt=adapt, batchnorm="eval", selective=False))
    after = {**pose_net.state_dict(), **{"depth." + k: v for k, v in depth_net.state_dict().items()}}
    assert all(torch.equal(before[k], after[k]) for k in before if "encoder" in k)
    assert any(not torch.equal(before[k], after[k]) for k in before if k.startswith("decoder"))
    assert any(not torch.equal(before[k], after[k]) for k in before if k.startswith("depth.decoder"))
    moved = [not torch.equal(before[k], after[k]) for k in before if k.startswith("attention.")]
    assert any(moved) == attention_moves


class _AdamCount:
    """Counts the Adams built and the steps taken while SOA runs."""

    def __init__(self, monkeypatch):
        self.built, self.steps = 0, 0
        real_init, real_step = torch.optim.Adam.__init__, torch.optim.Adam.step
        counter = self

        def init(opt, *a, **k):
            counter.built += 1
            real_init(opt, *a, **k)

        def step(opt, *a, **k):
            counter.steps += 1
            return real_step(opt, *a, **k)

        monkeypatch.setattr(torch.optim.Adam, "__init__", init)
        monkeypatch.setattr(torch.optim.Adam, "step", step)


@pytest.mark.parametrize("selective, reset, update, built, steps_a_snippet", [
    (True, "when_selective", "every_pass", 1 + (FRAMES - 2), 1),   # released --select-best 1: look, step, look
    (False, "when_selective", "every_pass", 1, 2),                 # released --select-best 0: one Adam, 2 steps
    (False, "snippet", "drop_last", 1 + (FRAMES - 2), 1),          # orbsfm: a new Adam a snippet, last step dropped
    (False, "sequence", "drop_last", 1, 1),
])
def test_the_soa_loop_builds_and_steps_adam_as_each_setting_says(scene, monkeypatch, selective, reset, update,
                                                                 built, steps_a_snippet):
    count = _AdamCount(monkeypatch)
    _, rec = _run(scene, SoaOptions(iterations=1, selective=selective, reset_optimizer=reset,
                                    unselected_update=update, batchnorm="eval"))
    assert (count.built, count.steps) == (built, steps_a_snippet * (FRAMES - 2))
    if not selective and update == "every_pass":  # the pose is the final weights' look, one past the 2 passes
        assert (rec.selected[rec.adapted] == 2).all()


@pytest.mark.parametrize("selective", [True, False])
def test_the_batchnorm_only_control_builds_no_optimizer(scene, monkeypatch, selective):
    count = _AdamCount(monkeypatch)  # Adam's import of torch._dynamo costs a job 2-4 s
    _, rec = _run(scene, SoaOptions(iterations=0, selective=selective, reset_optimizer="snippet",
                                    unselected_update="drop_last"))
    assert (count.built, count.steps) == (0, 0)
    assert rec.adapted.sum() == FRAMES - 2 and (rec.selected[rec.adapted] == 0).all()


def test_without_selection_every_pass_takes_the_pose_of_the_final_weights(scene):
    from orbsfm.infer.trajectory import batch_inputs

    depth_net, pose_net, _ = load_networks(scene["checkpoint"])
    p, o = scene["fog"]
    snippets = SnippetDataset([p], [o], length=3)
    options = SoaOptions(iterations=1, selective=False, reset_optimizer="when_selective", unselected_update="every_pass",
                         batchnorm="eval")
    vec, rec = adapt_sequence(depth_net, pose_net, snippets, options)
    last = int(rec.adapted.nonzero()[0][-1])
    _, net, orb, _ = batch_inputs([snippets[last]], "cpu")
    with torch.no_grad():  # after the sequence the networks hold the last snippet's final weights
        pose = pose_net(torch.cat([net[:, 0], net[:, 1]], 1), torch.cat([orb[:, 0], orb[:, 1]], 1))
    assert np.allclose(vec[last], pose.double().numpy()[0], rtol=1e-6, atol=1e-9)


def test_soa_takes_the_training_loss_options(scene):
    from orbsfm.adapt.soa import snippet_losses
    from orbsfm.infer.trajectory import batch_inputs
    from orbsfm.models.loss_options import RELEASED_LOSS

    plain = _run(scene, SoaOptions(iterations=0, batchnorm="eval"))[1]
    options = SoaOptions(iterations=0, batchnorm="eval", loss=RELEASED_LOSS, depth_batches="frame")
    released = _run(scene, options)[1]
    # the same weights look (no step): the poses are equal, and each snippet's selection loss is the
    # released loss (on normalised frames, depths frame by frame) of that snippet, computed here apart
    assert np.allclose(released.vectors, plain.vectors)
    depth_net, pose_net, _ = load_networks(scene["checkpoint"])
    depth_net.eval(), pose_net.eval()
    p, o = scene["fog"]
    items = SnippetDataset([p], [o], length=options.snippet_length)
    for t in (0, len(items) - 1):
        with torch.no_grad():
            rgb, net, orb, K = batch_inputs([items[t]], "cpu")
            out = snippet_losses(depth_net, pose_net, rgb, net, orb, K, options.weights, options.pairs,
                                 RELEASED_LOSS, "frame")
        expected = float(out["photometric"] + options.selection_geometry_weight * out["geometry"])
        assert released.losses[t, 0] == pytest.approx(expected, rel=1e-6)
        assert abs(plain.losses[t, 0] - expected) > 0.05 * expected, (plain.losses[t, 0], expected)


def test_consecutive_pairs_warp_each_frame_against_the_next(scene):
    from orbsfm.adapt.soa import snippet_losses
    from orbsfm.infer.trajectory import batch_inputs

    depth_net, pose_net, _ = load_networks(scene["checkpoint"])
    depth_net.eval(), pose_net.eval()
    p, o = scene["fog"]
    items = SnippetDataset([p], [o], length=3)
    with torch.no_grad():
        rgb, net, orb, K = batch_inputs([items[0]], "cpu")
        first = snippet_losses(depth_net, pose_net, rgb, net, orb, K, SoaOptions().weights, "target_first")
        cons = snippet_losses(depth_net, pose_net, rgb, net, orb, K, SoaOptions().weights, "consecutive")
        two = SnippetDataset([p], [o], length=2)
        r01, n01, o01, _ = batch_inputs([two[0]], "cpu")
        r12, n12, o12, _ = batch_inputs([two[1]], "cpu")
        a = snippet_losses(depth_net, pose_net, r01, n01, o01, K, SoaOptions().weights)
        b = snippet_losses(depth_net, pose_net, r12, n12, o12, K, SoaOptions().weights)
    # consecutive = the (0, 1) and (1, 2) pair terms; target_first has (0, 2) instead of (1, 2)
    assert torch.allclose(cons["photometric"], a["photometric"] + b["photometric"], rtol=1e-5)
    assert not torch.allclose(first["photometric"], cons["photometric"])
    assert torch.equal(first["pose"], cons["pose"])


def test_soa_adds_the_arc_prior_of_its_weights_over_every_pose_of_the_snippet(scene):
    from orbsfm.adapt.soa import snippet_losses
    from orbsfm.infer.trajectory import batch_inputs
    from orbsfm.models.losses import arc_prior
    from orbsfm.train.options import LossWeights

    depth_net, pose_net, _ = load_networks(scene["checkpoint"])
    depth_net.eval(), pose_net.eval()
    p, o = scene["fog"]
    with torch.no_grad():
        rgb, net, orb, K = batch_inputs([SnippetDataset([p], [o], length=3)[0]], "cpu")
        off = snippet_losses(depth_net, pose_net, rgb, net, orb, K, LossWeights())
        on = snippet_losses(depth_net, pose_net, rgb, net, orb, K, LossWeights(arc=0.5))
        poses = [pose_net(torch.cat([net[:, a], net[:, c]], 1), torch.cat([orb[:, a], orb[:, c]], 1))
                 for a, c in ((0, 1), (1, 0), (0, 2), (2, 0))]
    assert "arc" not in off
    assert float(on["arc"]) == pytest.approx(float(arc_prior(torch.cat(poses))), rel=1e-5)
    assert float(on["total"] - off["total"]) == pytest.approx(0.5 * float(on["arc"]), rel=1e-4)


def test_adapt_id_names_every_option():
    assert SoaOptions().adapt_id == SoaOptions().adapt_id
    assert SoaOptions(iterations=3).adapt_id != SoaOptions().adapt_id
    assert SoaOptions.from_mapping({"selective": False}).adapt_id == SoaOptions(selective=False).adapt_id
    with pytest.raises(ValueError, match="unknown adaptation option"):
        SoaOptions.from_mapping({"iteration": 3})
    with pytest.raises(ValueError, match="selection_loss"):
        SoaOptions(selection_loss="ssim")
    # settings written when reset_optimizer was a yes / no still read
    assert SoaOptions.from_mapping({"reset_optimizer": False}).reset_optimizer == "sequence"
    assert SoaOptions.from_mapping({"reset_optimizer": True}) == SoaOptions()
    with pytest.raises(ValueError, match="unselected_update must be one of"):
        SoaOptions(unselected_update="never")


def test_infer_and_adapt_commands_write_poses_and_records(scene, tmp_path):
    p, o = scene["fog"]
    ck = scene["checkpoint"]
    before = load_checkpoint(ck)["pose_net"]
    assert main(["-q", "infer", "--checkpoint", str(ck), "--store", str(p), "--orb", str(o),
                 "--out", str(tmp_path / "plain.txt"), "--record", str(tmp_path / "plain.h5")]) == 0
    opts = json.dumps({"iterations": 1})
    assert main(["-q", "adapt", "--checkpoint", str(ck), "--store", str(p), "--orb", str(o), "--options", opts,
                 "--out", str(tmp_path / "soa.txt"), "--record", str(tmp_path / "soa.h5"),
                 "--adapted-checkpoint", str(tmp_path / "adapted.pt")]) == 0
    for name in ("plain", "soa"):
        poses = read_pose_file(tmp_path / f"{name}.txt").poses
        assert poses.shape == (FRAMES, 4, 4) and np.allclose(poses[0], np.eye(4))
        with h5py.File(tmp_path / f"{name}.h5") as f:
            assert f["vectors"].shape == (FRAMES - 1, 6) and f["poses"].shape == (FRAMES, 4, 4)
            assert np.allclose(f["poses"][:], poses, atol=1e-8)
    with h5py.File(tmp_path / "soa.h5") as f:
        assert f["soa/losses"].shape == (FRAMES - 1, 2)
        assert f.attrs["adapt_id"] == SoaOptions(iterations=1).adapt_id
        sel = f["soa/selected"][:]
        ad = f["soa/adapted"][:]
        assert (f["soa/losses"][:][ad, sel[ad]] <= f["soa/losses"][:][ad, 0]).all()
    # the trained checkpoint is untouched; the adapted weights are elsewhere and differ
    after = load_checkpoint(ck)["pose_net"]
    assert all(torch.equal(before[k], after[k]) for k in before)
    adapted = load_checkpoint(tmp_path / "adapted.pt")["pose_net"]
    assert any(not torch.equal(before[k], adapted[k]) for k in before)


def test_infer_refuses_an_orb_posenet_without_orb(scene, tmp_path, capsys):
    p, _ = scene["fog"]
    assert main(["-q", "infer", "--checkpoint", str(scene["checkpoint"]), "--store", str(p),
                 "--out", str(tmp_path / "x.txt")]) == 2
    assert "needs ORB" in capsys.readouterr().err
    assert not (tmp_path / "x.txt").exists()
