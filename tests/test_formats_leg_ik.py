"""Analytic two-bone leg IK and the foot-preserving DeepMimic retarget (mocon.formats.leg_ik)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from mocon.body import load_body_model
from mocon.formats import deepmimic as dm
from mocon.formats.leg_ik import LEGS, forward_kinematics_np, min_rotations, solve_leg_ik
from mocon.formats.retarget import Y_UP_TO_Z_UP

FEET = [7, 8, 10, 11]  # ankles and SMPL foot joints


@pytest.fixture(scope="module")
def rest() -> np.ndarray:
    return load_body_model("free").rest_joints(torch.zeros(10, dtype=torch.float64)).numpy()


def _random_motion(rest: np.ndarray, t: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    poses = rng.normal(scale=0.3, size=(t, 24, 3))
    trans = rng.normal(scale=0.5, size=(t, 3))
    for _, k, _ in LEGS.values():  # knees are hinges (about the thigh's +X), as in the retargeted clips
        poses[:, k] = 0.0
        poses[:, k, 0] = rng.uniform(-0.2, 2.0, t)
    return poses, trans


def _reachable_targets(rest, poses, trans, seed):
    """Ankle targets another random leg pose reaches (so they are reachable by construction)."""
    other = poses.copy()
    rng = np.random.default_rng(seed)
    for h, k, _ in LEGS.values():
        other[:, h] = rng.normal(scale=0.6, size=(len(poses), 3))
        other[:, k] = np.stack(
            [rng.uniform(0.05, 2.0, len(poses)), np.zeros(len(poses)), np.zeros(len(poses))], 1
        )
    pos, _ = forward_kinematics_np(other, trans, rest)
    return {side: pos[:, a] for side, (_, _, a) in LEGS.items()}


def _rot_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.linalg.norm(
        Rotation.from_matrix((np.swapaxes(a, -1, -2) @ b).reshape(-1, 3, 3)).as_rotvec(), axis=-1
    )


def test_reaches_reachable_targets_and_keeps_feet(rest):
    poses, trans = _random_motion(rest, 200, 0)
    targets = _reachable_targets(rest, poses, trans, 1)
    new, flex = solve_leg_ik(poses, trans, rest, targets)
    pos, rot = forward_kinematics_np(new, trans, rest)
    _, rot0 = forward_kinematics_np(poses, trans, rest)
    for side, (_, _, a) in LEGS.items():
        assert np.abs(pos[:, a] - targets[side]).max() < 1e-6
        assert (flex[side] >= 0).all() and (flex[side] <= np.pi).all()
    assert _rot_angle(rot[:, FEET], rot0[:, FEET]).max() < 1e-9  # foot world orientation kept
    changed = sorted({j for leg in LEGS.values() for j in leg})
    keep = [j for j in range(24) if j not in changed]
    np.testing.assert_allclose(new[:, keep], poses[:, keep])


def test_knee_flexes_about_its_hinge_in_the_positive_sense(rest):
    """From the zero pose, targets nearer the hip bend the knee backwards (positive about +X)."""
    t = 50
    poses, trans = np.zeros((t, 24, 3)), np.zeros((t, 3))
    pos0, _ = forward_kinematics_np(poses, trans, rest)
    frac = np.linspace(0.5, 0.99, t)[:, None]
    targets = {s: pos0[:, h] + frac * (pos0[:, a] - pos0[:, h]) for s, (h, _, a) in LEGS.items()}
    new, flex = solve_leg_ik(poses, trans, rest, targets)
    for side, (_, k, a) in LEGS.items():
        assert (new[:, k, 0] > 0).all()  # flexion: positive rotation about the thigh's +X
        assert np.all(np.diff(flex[side]) < 0)  # nearer target, more flexion
        pos, rot = forward_kinematics_np(new, trans, rest)
        shin = np.einsum("tji,tj->ti", rot[:, 0], pos[:, a] - pos[:, k])
        thigh = rest[k] - rest[LEGS[side][0]]
        assert (
            shin[:, 2] < thigh[2] / np.linalg.norm(thigh) * np.linalg.norm(shin, axis=1)
        ).all()  # shin back


def test_unreachable_targets_clamp_to_a_straight_leg(rest):
    t = 20
    poses, trans = _random_motion(rest, t, 3)
    pos0, _ = forward_kinematics_np(poses, trans, rest)
    rng = np.random.default_rng(4)
    far = {}
    for side, (h, _, _) in LEGS.items():
        u = rng.normal(size=(t, 3))
        far[side] = pos0[:, h] + 3.0 * u / np.linalg.norm(u, axis=1, keepdims=True)
    far["left"][0] = pos0[0, 1]  # target on the hip itself: no direction
    new, flex = solve_leg_ik(poses, trans, rest, far)
    assert np.isfinite(new).all()
    pos, _ = forward_kinematics_np(new, trans, rest)
    for side, (h, k, a) in LEGS.items():
        sl = slice(1, None) if side == "left" else slice(None)
        assert np.allclose(flex[side][sl], 0.0)
        # most extended leg, aimed at the target
        aim = far[side][sl] - pos[sl, h]
        leg = pos[sl, a] - pos[sl, h]
        cos = np.einsum("ti,ti->t", aim, leg) / np.linalg.norm(aim, axis=1) / np.linalg.norm(leg, axis=1)
        assert (cos > 1 - 1e-9).all()
        l1, l2 = np.linalg.norm(rest[k] - rest[h]), np.linalg.norm(rest[a] - rest[k])
        assert (np.linalg.norm(leg, axis=1) > 0.99 * (l1 + l2)).all()


def test_min_rotations_edge_cases():
    a = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 0.0], [0, 0, 2.0]])
    b = np.array([[0, 1.0, 0], [0, -3.0, 0], [1.0, 0, 0], [0, 0, 1.0]])
    m = min_rotations(a, b)
    np.testing.assert_allclose(m[0] @ a[0], b[0], atol=1e-12)
    np.testing.assert_allclose(m[1] @ a[1], [0, -1.0, 0], atol=1e-12)
    np.testing.assert_allclose(m[2], np.eye(3))
    np.testing.assert_allclose(m[3], np.eye(3), atol=1e-12)


def test_load_deepmimic_on_freebody_puts_ankles_where_the_scaled_clip_does(rest):
    body = load_body_model("free")
    motion = dm.load_deepmimic("walk", body=body)
    assert motion.body_model == "free" and motion.shape.shape == (10,)
    clip = dm.read_clip("walk")
    assert motion.num_frames == clip.frames.shape[0]
    pos_dm, rot_dm = dm.clip_forward_kinematics(clip.frames)
    s = dm.leg_scale(rest)
    assert 0.9 < s < 1.0  # FreeBody's legs are ~5 % shorter than DeepMimic's
    pos, rot = forward_kinematics_np(motion.poses, motion.trans, rest)
    np.testing.assert_allclose(pos[:, 0], s * pos_dm[:, 0] @ Y_UP_TO_Z_UP.T, atol=1e-9)  # scaled root
    for side, (_, _, a) in LEGS.items():
        want = s * pos_dm[:, dm.DM_LINKS.index(f"{side}_ankle")] @ Y_UP_TO_Z_UP.T
        assert np.abs(pos[:, a] - want).max() < 1e-6
    # the feet keep the bone-direction retarget's (the clip's) world orientation
    plain, trans = dm.retarget_frames(clip.frames, rest)
    _, rot0 = forward_kinematics_np(plain, trans, rest)
    assert _rot_angle(rot[:, FEET], rot0[:, FEET]).max() < 1e-9
    # and the upper body is untouched
    np.testing.assert_allclose(motion.poses[:, [0, 3, 6, 9, 12, 16, 18]], plain[:, [0, 3, 6, 9, 12, 16, 18]])
    with pytest.raises(Exception, match="either rest or body"):
        dm.load_deepmimic("walk", body=body, rest=rest)
