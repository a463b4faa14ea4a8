"""The trainer: deterministic batches, exact resume after a kill, a clear stop
on NaN, checkpoints read with weights_only, and a loss that goes down."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import torch

from conftest import make_stores
from orbsfm.data.snippets import SnippetDataset
from orbsfm.errors import InvalidValueError
from orbsfm.orb.params import OrbParams
from orbsfm.train.checkpoint import load_checkpoint
from orbsfm.train.options import RunOptions
from orbsfm.train.sampler import IterationBatchSampler
from orbsfm.train.trainer import Trainer, TrainingDiverged

SIZE = (128, 64)  # DepthNet needs multiples of 32 and at least 64 rows


@pytest.fixture(scope="module")
def tiny_sets(tiny_trees, tmp_path_factory):
    # 64 rows leave room for 3 ORB pyramid levels at scale factor 2
    prep, orb = make_stores(tiny_trees, tmp_path_factory.mktemp("trainer"), SIZE, OrbParams(nlevels=3))
    return SnippetDataset(prep, orb), SnippetDataset(prep[1:], orb[1:])


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _options(**kw) -> RunOptions:
    # quarter-width networks (the synthetic default's): 4x cheaper steps and checkpoints
    base = dict(posenet="attention", depth_encoder=18, depth_width=0.25, pose_width=0.25, iterations=4,
                batch_size=2, num_workers=0,
                val_every=2, val_snippets=2, checkpoint_every=2, seed=3)
    return RunOptions.from_mapping({**base, **kw})


def test_batches_are_a_pure_function_of_seed_and_iteration():
    full = list(IterationBatchSampler(10, 4, seed=1, start=0, stop=6))
    resumed = list(IterationBatchSampler(10, 4, seed=1, start=3, stop=6))
    assert resumed == full[3:]
    stream = sum(full, [])
    assert sorted(stream[:10]) == list(range(10)) and sorted(stream[10:20]) == list(range(10))
    assert list(IterationBatchSampler(10, 4, seed=2, start=0, stop=6)) != full


def test_resume_after_a_kill_gives_the_same_weights(tiny_sets, tmp_path):
    train, val = tiny_sets
    straight = Trainer(_options(), train, val, tmp_path / "a", device="cpu")
    straight.train(progress=False)

    first = Trainer(_options(), train, val, tmp_path / "b", device="cpu")
    first.train(stop_at=2, progress=False)  # the job is killed after iteration 2's checkpoint
    del first
    second = Trainer(_options(), train, val, tmp_path / "b", device="cpu")
    assert second.resume() and second.iteration == 2
    second.train(progress=False)

    for net in ("depth_net", "pose_net"):
        a, b = getattr(straight, net).state_dict(), getattr(second, net).state_dict()
        assert all(torch.equal(a[k], b[k]) for k in a), net
    rows = lambda d: [r for r in csv.DictReader((d / "log.csv").open()) if r["total"]]
    assert [r["total"] for r in rows(tmp_path / "a")] == [r["total"] for r in rows(tmp_path / "b")]
    assert len(rows(tmp_path / "b")) == 4
    state = load_checkpoint(tmp_path / "b" / "checkpoint_latest.pt")
    assert state["iteration"] == 4 and state["options"]["posenet"] == "attention"
    assert (tmp_path / "b" / "checkpoint_best.pt").is_file()


def test_a_nan_loss_stops_with_a_clear_message_and_keeps_the_last_good_checkpoint(tiny_sets, tmp_path, monkeypatch):
    train, _ = tiny_sets
    t = Trainer(_options(checkpoint_every=1), train, None, tmp_path / "n", device="cpu")
    t.train(stop_at=2, progress=False)
    good = load_checkpoint(tmp_path / "n" / "checkpoint_latest.pt")
    real = t.compute_losses

    def poisoned(inputs):
        out = real(inputs)
        out["photometric"] = out["photometric"] * float("nan")
        return out

    monkeypatch.setattr(t, "compute_losses", poisoned)
    with pytest.raises(TrainingDiverged, match=r"loss became non-finite at iteration 3 \(total=.*photometric=nan"):
        t.train(progress=False)
    kept = load_checkpoint(tmp_path / "n" / "checkpoint_latest.pt")
    assert kept["iteration"] == 2
    assert all(torch.equal(good["depth_net"][k], kept["depth_net"][k]) for k in good["depth_net"])


def test_checkpoints_are_loaded_with_weights_only(tmp_path):
    from orbsfm.errors import InputError

    bad = tmp_path / "evil.pt"
    torch.save({"payload": np.dtype}, bad)  # an arbitrary Python object: refused by weights_only
    with pytest.raises(InputError, match="not a readable orbsfm checkpoint"):
        load_checkpoint(bad)
    with pytest.raises(InputError, match="checkpoint does not exist"):
        load_checkpoint(tmp_path / "none.pt")


def test_flip_mirrors_images_orb_and_the_principal_point(tiny_sets):
    train, _ = tiny_sets
    t = Trainer(_options(), train, None, "/nonexistent", device="cpu")
    batch = torch.utils.data.default_collate([train[0], train[1]])
    plain = t.process_batch(batch, None)
    for it in range(8):  # some iteration flips some sample
        flipped = t.process_batch(batch, it)
        for i in range(2):
            if not torch.equal(flipped["rgb"][i], plain["rgb"][i]):
                assert torch.equal(flipped["rgb"][i], plain["rgb"][i].flip(-1))
                assert torch.equal(flipped["orb"][i], plain["orb"][i].flip(-1))
                assert flipped["K"][i, 0, 2] == pytest.approx(SIZE[0] - 1 - plain["K"][i, 0, 2].item())
                return
    pytest.fail("no sample flipped in 8 iterations")


def test_jitter_changes_what_the_networks_see_by_one_factor_a_snippet_and_not_the_losses_frames(tiny_sets):
    from orbsfm.data.snippets import normalize_rgb

    train, _ = tiny_sets
    batch = torch.utils.data.default_collate([train[0], train[1]])
    off = Trainer(_options(flip=False), train, None, "/nonexistent", device="cpu").process_batch(batch, 5)
    assert torch.equal(off["net_rgb"], normalize_rgb(off["rgb"]))  # p 0: the inputs are the frames
    bright = {"p": 1.0, "brightness": 0.2, "contrast": 0.0, "saturation": 0.0, "hue": 0.0}
    t = Trainer(_options(flip=False, jitter=bright), train, None, "/nonexistent", device="cpu")
    on = t.process_batch(batch, 5)
    assert torch.equal(on["rgb"], off["rgb"])  # the losses compare the stored frames
    assert torch.equal(t.process_batch(batch, 5)["net_rgb"], on["net_rgb"])  # a pure function of (seed, iteration)
    assert not torch.equal(t.process_batch(batch, 6)["net_rgb"], on["net_rgb"])
    factors = []
    for i in range(2):
        seen = on["net_rgb"][i] * 0.225 + 0.45  # undo the normalisation: the jittered frames in [0, 1]
        lit = (off["rgb"][i] > 0.05) & (off["rgb"][i] < 0.75)  # neither dark nor clipped at 1 by a 1.2x gain
        ratio = seen[lit] / off["rgb"][i][lit]
        assert 0.8 <= float(ratio.mean()) <= 1.2 and float(ratio.std()) < 1e-4  # one gain for all 3 frames
        factors.append(float(ratio.mean()))
    assert abs(factors[0] - factors[1]) > 1e-3  # each snippet its own draw
    with pytest.raises(InvalidValueError, match="jitter.p"):
        _options(jitter={"p": 1.5})


def test_still_pairs_differ_by_noise_alone_and_an_antisymmetric_posenet_pays_only_for_the_noise(tiny_sets):
    from orbsfm.train.augment import still_pairs
    from orbsfm.train.options import StillOptions

    frames = torch.rand(2, 3, 64, 128, generator=torch.Generator().manual_seed(0)) * 0.8 + 0.1  # never clipped
    a, b = still_pairs(frames, StillOptions(weight=1.0, noise=2.0, gain=0.0), torch.Generator().manual_seed(1))
    assert float((a - frames).std()) * 255 == pytest.approx(2.0, rel=0.02)
    assert float((a - b).std()) * 255 == pytest.approx(2.0 * 2**0.5, rel=0.02)  # independent noise each
    train, _ = tiny_sets
    batch = torch.utils.data.default_collate([train[0], train[1]])
    for noise, zero in ((0.0, True), (2.0, False)):
        t = Trainer(_options(pose_antisymmetric=True, still={"weight": 1.0, "noise": noise, "gain": 0.0}), train,
                    None, "/nonexistent", device="cpu")
        t.pose_net.swap_weight = 1.0
        inputs = t.process_batch(batch, None)
        with torch.no_grad():
            loss = float(t.still_loss(inputs, t.compute_losses(inputs)["pose_scale"]))
        assert (loss == 0.0) is zero  # two equal views: no motion, by construction; noisy ones move
    with pytest.raises(InvalidValueError, match="still.noise"):
        _options(still={"noise": -1})


def test_the_arc_prior_adds_its_weight_times_the_arc_term_over_every_pose_of_the_snippet(tiny_sets):
    from orbsfm.models.losses import arc_prior

    train, _ = tiny_sets
    batch = torch.utils.data.default_collate([train[0], train[1]])
    out = {}
    for arc in (0.0, 0.25):
        t = Trainer(_options(weights={"arc": arc}), train, None, "/nonexistent", device="cpu")
        inputs = t.process_batch(batch, None)
        with torch.no_grad():
            out[arc] = t.compute_losses(inputs)
            poses = t.predict_poses(inputs["net_rgb"], inputs["orb"])
    assert "arc" not in out[0.0]  # off: the loss, and its floats, as before
    expected = arc_prior(torch.cat(list(poses.values())))
    assert float(out[0.25]["arc"]) == pytest.approx(float(expected), rel=1e-6) and float(expected) > 0
    assert float(out[0.25]["total"] - out[0.0]["total"]) == pytest.approx(0.25 * float(expected), rel=1e-4)
    late = Trainer(_options(weights={"arc": 0.25}, arc_from=5), train, None, "/nonexistent", device="cpu")
    with torch.no_grad():
        before = late.compute_losses(late.process_batch(batch, None))
        late.iteration = 5
        after = late.compute_losses(late.process_batch(batch, None))
    assert "arc" not in before and float(after["arc"]) == pytest.approx(float(expected), rel=1e-6)
    assert float(before["total"]) == float(out[0.0]["total"])
    with pytest.raises(InvalidValueError, match="arc"):
        _options(weights={"arc": -1.0})
    with pytest.raises(InvalidValueError, match="arc_from"):
        _options(arc_from=-1)


def test_overfitting_one_snippet_cuts_the_photometric_loss_by_half(tiny_sets, tmp_path):
    """The issue asks for half in 200 steps; on the synthetic world 30 already do it
    (benchmarks/bench_train.py runs the full 200: see docs/BENCHMARKS.md)."""
    train, _ = tiny_sets
    one = torch.utils.data.Subset(SnippetDataset([train.prepared[0]]), [0])  # one snippet, RGB only
    # full-width networks (the paper's): quarter width plateaus at 0.6 of the first loss (30 or 60 steps)
    t = Trainer(_options(posenet="baseline", iterations=30, batch_size=1, flip=False, checkpoint_every=1000,
                         depth_width=1.0, pose_width=1.0),
                one, None, tmp_path / "o", device="cpu")
    batch = torch.utils.data.default_collate([one[0]])
    with torch.no_grad():
        before = float(t.compute_losses(t.process_batch(batch, None))["photometric"])
    t.train(progress=False)
    with torch.no_grad():
        after = float(t.compute_losses(t.process_batch(batch, None))["photometric"])
    assert after < 0.5 * before, (before, after)


def test_work_state_is_kept_only_for_the_same_options_and_stores(tmp_path, caplog):
    from orbsfm.train.workstate import fingerprint, fresh_work_state

    store = tmp_path / "s.zarr"
    store.mkdir()
    (store / "zarr.json").write_text('{"attributes": {"created_utc": "1"}}')
    manifest = tmp_path / "manifest.json"
    manifest.write_text("{}")
    key = fingerprint({"lr": 1e-4}, manifest, [store])
    assert fingerprint({"lr": 1e-4}, manifest, [store]) == key
    assert fingerprint({"lr": 2e-4}, manifest, [store]) != key
    work = tmp_path / "train"
    fresh_work_state(work, key)
    (work / "checkpoint_latest.pt").write_bytes(b"x")
    fresh_work_state(work, key)  # a killed job restarted on the same inputs: resume
    assert (work / "checkpoint_latest.pt").is_file()
    (store / "zarr.json").write_text('{"attributes": {"created_utc": "2"}}')  # the store was re-prepared
    fresh_work_state(work, fingerprint({"lr": 1e-4}, manifest, [store]))
    assert not (work / "checkpoint_latest.pt").exists() and "starting afresh" in caplog.text
