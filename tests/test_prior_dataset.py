"""mocon.prior.dataset: pairs, CMA-ES pseudo ground truth, shards that a rerun skips."""

import copy
import json
import os

import numpy as np
import pytest

from mocon import config
from mocon.control.tracker import lead_targets
from mocon.errors import MoconError
from mocon.prior.dataset import SHARD_KEYS, load_dataset, prior_config, select_pairs, write_dataset


def small_settings(generations: int = 3, shard_size: int = 2) -> dict:
    ds = copy.deepcopy(prior_config()["dataset"])
    ds["cmaes"]["generations"] = generations
    ds["shard_size"] = shard_size
    return ds


def test_select_pairs_deterministic_and_in_range():
    a = select_pairs(["walk", "kick"], 20, seed=3, fps=30)
    assert a == select_pairs(["walk", "kick"], 20, seed=3, fps=30)
    assert a != select_pairs(["walk", "kick"], 20, seed=4, fps=30)
    assert all(t >= 1 for _, t in a) and {c for c, _ in a} <= {"walk", "kick"}


def test_writer_resumes_without_redoing_shards(tmp_path):
    ds = small_settings()
    out = tmp_path / "data"
    r = write_dataset(["walk"], out, pairs=4, seed=0, settings=ds, progress=False)
    assert (r["done"], r["skipped"]) == (2, 0)
    files = sorted(out.glob("shard_*.npz"))
    assert len(files) == 2
    first = load_dataset(out)
    for k in SHARD_KEYS:
        assert first[k].shape[0] == 4
    # pseudo GT: finite, std floored, fixed coordinates pinned, CMA-ES never worse than dq = 0
    assert np.isfinite(first["mu"]).all() and (first["std"] >= ds["min_std"] - 1e-12).all()
    assert (first["best_loss"] <= first["zero_loss"] + 1e-12).all()
    # corrections are relative to the tracker's base target (lead recorded in meta.json)
    lead = json.loads((out / "meta.json").read_text())["settings"]["target_lead"]
    assert lead == config.load("control")["target_lead"] > 0
    np.testing.assert_allclose(first["base"], lead_targets(first["ref_state"], lead))
    assert np.abs(first["base"] - first["ref_state"][:, 6:57]).max() > 1e-3

    mtime0 = os.stat(files[0]).st_mtime_ns
    files[1].unlink()
    r = write_dataset(["walk"], out, pairs=4, seed=0, settings=ds, progress=False)
    assert (r["done"], r["skipped"]) == (1, 1)
    assert os.stat(files[0]).st_mtime_ns == mtime0  # not rewritten
    again = load_dataset(out)
    for k in SHARD_KEYS:  # the redone shard is the same (seeded per shard)
        np.testing.assert_array_equal(again[k], first[k])
    r = write_dataset(["walk"], out, pairs=4, seed=0, settings=ds, progress=False)
    assert (r["done"], r["skipped"]) == (0, 2)
    with pytest.raises(MoconError, match="other clips"):
        write_dataset(["walk"], out, pairs=4, seed=1, settings=ds, progress=False)


def test_unknown_clip(tmp_path):
    with pytest.raises(MoconError, match="unknown DeepMimic clip"):
        write_dataset(["nope"], tmp_path, pairs=2, settings=small_settings(), progress=False)


def test_tracked_states_are_the_tracked_path_with_the_trackers_reference(tmp_path):
    """dataset.states: tracked draws the pairs from a tracked trajectory (#14: the states the tracker
    visits): start states near the traced path's, the tracker's grounded reference and base targets,
    frames only where the track got to; the tracks are cached and not redone; CMA-ES with spread
    'widths' leaves the coordinates the tracker never samples at zero."""
    from mocon.control.samplers import sampling_widths

    ds = small_settings(generations=2)
    ds["states"] = "tracked"
    ds["tracking"] = {"num_samples": 16, "num_saved": 4, "seed": 0, "max_frames": 6, "threads": 1}
    ds["cmaes"]["spread"] = "widths"
    ds["noise"] = {k: 0.0 for k in ds["noise"]}
    out = tmp_path / "data"
    write_dataset(["walk"], out, pairs=6, seed=0, settings=ds, progress=False)
    track = np.load(out / "tracks" / "walk.npz")
    f = track["states"].shape[0]
    assert 2 <= f <= 6
    data = load_dataset(out)
    assert (data["frame"] >= 1).all() and (data["frame"] < f).all()
    np.testing.assert_allclose(data["state"], track["states"][data["frame"] - 1])  # noise 0
    np.testing.assert_allclose(data["ref_state"], track["ref_states"][data["frame"]])
    np.testing.assert_allclose(data["base"], track["base"][data["frame"]])
    # the tracked path is the character's, not the clip's interpolation
    assert np.abs(track["states"][1:] - track["ref_states"][1:]).max() > 1e-3
    fixed = sampling_widths() == 0
    assert fixed.any() and np.abs(data["mu"][:, fixed]).max() == 0.0
    assert np.abs(data["mu"][:, ~fixed]).max() > 0.0
    stamp = os.stat(out / "tracks" / "walk.npz").st_mtime_ns
    for shard in out.glob("shard_*.npz"):
        shard.unlink()
    write_dataset(["walk"], out, pairs=6, seed=0, settings=ds, progress=False)
    assert os.stat(out / "tracks" / "walk.npz").st_mtime_ns == stamp
    bad = copy.deepcopy(ds)
    bad["states"] = "sampled"
    with pytest.raises(MoconError, match="dataset.states"):
        write_dataset(["walk"], tmp_path / "bad", pairs=2, settings=bad, progress=False)
    bad = copy.deepcopy(ds)
    bad["cmaes"]["spread"] = "sigma"
    with pytest.raises(MoconError, match="dataset.cmaes.spread"):
        write_dataset(["walk"], tmp_path / "bad", pairs=2, settings=bad, progress=False)
    assert not (tmp_path / "bad").exists()  # refused before anything was written


def test_cli_prior_data_quiet_prints_only_its_summary(tmp_path, capfd):
    from mocon.cli import main

    config.use_overlay({"prior": {"dataset": {"cmaes": {"generations": 2}, "shard_size": 2}}})
    try:
        assert main(["prior-data", "walk", "-o", str(tmp_path / "d"), "--pairs", "2", "--quiet"]) == 0
    finally:
        config.use_overlay(None)
    out, err = capfd.readouterr()
    assert "1 shards (1 written, 0 already there)" in out
    assert "prior-data shards" not in out + err  # no progress bar
    assert len(load_dataset(tmp_path / "d")["mu"]) == 2


def test_beam_pseudo_gt_is_what_the_tracker_kept(tmp_path):
    """dataset.pseudo_gt: beam (#14: the pseudo ground truth of the states the tracker visits): one shard
    per clip, a DeepMimic name or a motion file (the real captures); per frame t the K kept corrections
    (``best``, inside the sampler's box), each paired with its parent's state, and the frame's target the
    mean and floored std of those K; a rerun skips the clips done; a bad mode is refused."""
    from mocon.control.samplers import sampling_widths
    from mocon.formats.deepmimic import load_deepmimic

    clip_file = tmp_path / "real_walk.npz"
    load_deepmimic("walk", fps=30.0).slice(10, 30).save(clip_file)
    ds = small_settings()
    ds["pseudo_gt"] = "beam"
    k = 4
    ds["tracking"] = {"num_samples": 16, "num_saved": k, "seed": 0, "max_frames": 5, "threads": 1}
    out = tmp_path / "beam"
    r = write_dataset(["walk", str(clip_file)], out, pairs=1, settings=ds, progress=False)
    assert (r["done"], r["skipped"], r["shards"]) == (2, 0, 2)
    data = load_dataset(out)
    assert set(data["clip"]) == {"walk", "real_walk"}
    assert r["pairs"] == len(data["frame"]) == r["tracked"] * k * 4  # 4 transitions of 5 frames, K each
    w = sampling_widths()
    assert (np.abs(data["best"]) <= w + 1e-12).all()
    assert np.abs(data["best"][:, w > 0]).max() > 0.0
    for clip in ("walk", "real_walk"):
        for t in range(1, 5):
            rows = (data["clip"] == clip) & (data["frame"] == t)
            assert rows.sum() == k
            kept = data["best"][rows]
            np.testing.assert_allclose(data["mu"][rows], np.broadcast_to(kept.mean(axis=0), kept.shape))
            floor = np.where(w > 0, np.maximum(kept.std(axis=0), ds["min_std"]), ds["min_std"])
            np.testing.assert_allclose(data["std"][rows], np.broadcast_to(floor, kept.shape))
            # the start states are the character's (simulated), one frame behind the reference
            assert len(np.unique(data["ref_state"][rows], axis=0)) == 1
            assert np.abs(data["state"][rows] - data["ref_state"][rows]).max() > 1e-3
    stamp = os.stat(out / "shard_00000.npz").st_mtime_ns
    (out / "shard_00001.npz").unlink()
    r = write_dataset(["walk", str(clip_file)], out, pairs=1, settings=ds, progress=False)
    assert (r["done"], r["skipped"]) == (1, 1)
    assert os.stat(out / "shard_00000.npz").st_mtime_ns == stamp
    np.testing.assert_array_equal(load_dataset(out)["best"], data["best"])  # the same track again
    bad = copy.deepcopy(ds)
    bad["pseudo_gt"] = "oracle"
    with pytest.raises(MoconError, match="dataset.pseudo_gt"):
        write_dataset(["walk"], tmp_path / "bad", pairs=1, settings=bad, progress=False)
    with pytest.raises(MoconError, match="no such motion file"):
        write_dataset([str(tmp_path / "none.npz")], tmp_path / "bad2", pairs=1, settings=ds, progress=False)
