"""The latent motion prior: shipped weights, augmentation, training, the command, the latent fit."""

import numpy as np
import pytest
import roma
import torch

from mocon.cli import main
from mocon.errors import MoconError
from mocon.kinematic import synthetic
from mocon.kinematic.motion_prior import (
    HELD_OUT_CLIPS,
    HELD_OUT_REAL,
    load_prior,
    load_training_motions,
    mirror_poses,
    reconstruction_error,
    time_warp,
    train_prior,
)
from mocon.motion import Motion
from test_kinematic_helpers import body_model

torch.set_num_threads(1)


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    ra, rb = (roma.rotvec_to_rotmat(torch.as_tensor(np.array(x))) for x in (a, b))
    return float(roma.rotmat_geodesic_distance(ra, rb).mean())


def test_shipped_prior_reconstructs_held_out_clips_better_than_zero_and_mean_pose():
    from mocon.formats.deepmimic import is_clip

    model = load_prior()
    sources = model.meta["sources"]
    assert not set(HELD_OUT_CLIPS) & set(sources)  # trained without the test clips
    assert not [s for s in sources for held in HELD_OUT_REAL if held in s]  # nor bench/fit_real.py's
    train = load_training_motions([s for s in sources if is_clip(s)])  # the fetched captures are not here
    mean_rv = roma.rotmat_to_rotvec(
        roma.special_procrustes(roma.rotvec_to_rotmat(torch.as_tensor(np.concatenate(train))).mean(0))
    ).numpy()
    for body in load_training_motions(HELD_OUT_CLIPS):
        err = reconstruction_error(model, body)
        zero = _angle(body, np.zeros_like(body))
        mean = _angle(body, np.broadcast_to(mean_rv, body.shape))
        assert err < 0.7 * min(zero, mean), (err, zero, mean)  # measured: 0.12-0.17 vs >= 0.25 rad


def test_mirroring_swaps_sides_and_reflects_the_joints():
    body = body_model()
    m = load_training_motions(["walk"])[0][:10]
    poses = np.concatenate([np.zeros((10, 1, 3)), m], axis=1)
    assert np.allclose(mirror_poses(mirror_poses(poses)), poses)
    j = synthetic.pose(Motion(poses, np.zeros((10, 3)), np.zeros(10), 30.0), body).joints.numpy()
    jm = synthetic.pose(
        Motion(mirror_poses(poses), np.zeros((10, 3)), np.zeros(10), 30.0), body
    ).joints.numpy()
    # Zero root: canonical X is the body's left; the mirrored motion is the reflection x -> -x.
    from mocon.body.skeleton import JOINT_MIRROR

    ref = j[:, list(JOINT_MIRROR)] * np.array([-1.0, 1.0, 1.0])
    assert np.abs(jm - ref).max() < 0.01


def test_time_warp_resamples_at_the_given_speed():
    m = load_training_motions(["kick"])[0][:21]
    assert np.allclose(time_warp(m, 1.0), m)
    fast = time_warp(m, 2.0)
    assert fast.shape == (11, 23, 3)
    assert _angle(fast, m[::2]) < 1e-6
    assert time_warp(m, 0.5).shape == (41, 23, 3)


def test_training_improves_and_the_command_writes_weights_atomically(tmp_path, capsys):
    motions = load_training_motions(["kick", "punch"])
    small = {"window": 20, "batch": 8, "seed": 0, "progress": False}  # small batches: seconds on 2 cores
    short = train_prior(motions, epochs=2, **small)
    longer = train_prior(motions, epochs=40, **small)
    assert reconstruction_error(longer.double(), motions[0]) < reconstruction_error(
        short.double(), motions[0]
    )

    folder = tmp_path / "amass"
    folder.mkdir()
    poses = np.concatenate([np.zeros((30, 1, 3)), motions[0][:30]], axis=1)
    Motion(poses, np.zeros((30, 3)), np.zeros(10), 30.0).save(folder / "a.npz")
    out = tmp_path / "prior.pt"
    args = ["motion-prior-train", str(folder), "punch", "-o", str(out), "--epochs", "2", "--latent", "8"]
    args.append("--quiet")
    assert main(args) == 0
    model = load_prior(out)
    assert model.meta["sources"] == [str(folder), "punch"]
    assert model.latent_dim == 8
    assert main([*args[:-2], "0", "--quiet"]) == 2  # --latent 0
    assert main(["motion-prior-train", "no_such_clip", "-o", str(tmp_path / "x.pt"), "--quiet"]) == 2
    assert "not a folder, an .npz motion or a DeepMimic clip name" in capsys.readouterr().err
    assert not (tmp_path / "x.pt").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not torch")
    with pytest.raises(MoconError, match="not a motion-prior weights file"):
        load_prior(bad)
