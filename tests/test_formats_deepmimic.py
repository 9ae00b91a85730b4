import numpy as np
import pybullet as pb
import pybullet_data
import pytest
import torch
from scipy.spatial.transform import Rotation

from mocon.body.kinematics import forward_kinematics
from mocon.body.skeleton import JOINT_INDEX
from mocon.errors import MoconError
from mocon.formats import deepmimic as dm
from mocon.formats.retarget import Y_UP_TO_Z_UP


@pytest.fixture(scope="module")
def humanoid():
    """humanoid.urdf in a DIRECT pybullet client, loaded the way humanoid_stable_pd.py loads it."""
    cid = pb.connect(pb.DIRECT)
    body = pb.loadURDF(
        str(pybullet_data.getDataPath() + "/humanoid/humanoid.urdf"),
        globalScaling=0.25,
        useFixedBase=True,
        flags=pb.URDF_MAINTAIN_LINK_ORDER,
        physicsClientId=cid,
    )
    yield cid, body
    pb.disconnect(cid)


def _xyzw(q):
    q = np.asarray(q) / np.linalg.norm(q)  # the files hold some non-unit quaternions; we normalise
    return [q[1], q[2], q[3], q[0]]


def _pybullet_joints(humanoid, frames):
    """The clip's own forward kinematics: link-frame origins of humanoid.urdf, Y-up world, metres."""
    cid, body = humanoid
    out = np.zeros((len(frames), len(dm.DM_LINKS), 3))
    for t, f in enumerate(frames):
        pb.resetBasePositionAndOrientation(body, f[1:4], _xyzw(f[4:8]), physicsClientId=cid)
        for link, (start, width) in dm._ROW_SLOTS.items():
            value = _xyzw(f[start : start + 4]) if width == 4 else [f[start]]
            pb.resetJointStateMultiDof(body, link, value, physicsClientId=cid)
        states = pb.getLinkStates(
            body, list(range(len(dm.DM_LINKS))), computeForwardKinematics=True, physicsClientId=cid
        )
        out[t] = [s[4] for s in states]
    return out


def test_fifteen_clips_and_names():
    names = dm.clip_names()
    assert len(names) == 15 and {"walk", "run", "backflip", "cartwheel"} <= set(names)
    assert (
        dm.resolve_clip("walk")
        == dm.resolve_clip("humanoid3d_walk")
        == dm.resolve_clip("humanoid3d_walk.txt")
    )


def test_unknown_clip_lists_valid_names():
    with pytest.raises(MoconError, match="unknown DeepMimic clip 'moonwalk'.*backflip.*walk"):
        dm.load_deepmimic("moonwalk")


@pytest.mark.parametrize(
    "name", sorted(p.stem.removeprefix("humanoid3d_") for p in dm.motions_dir().glob("humanoid3d_*.txt"))
)
def test_retarget_matches_pybullet_fk(humanoid, name):
    clip = dm.read_clip(name)
    ref = _pybullet_joints(humanoid, clip.frames) @ Y_UP_TO_Z_UP.T
    poses, trans = dm.retarget_frames(clip.frames)
    joints, _ = forward_kinematics(torch.tensor(poses), torch.tensor(trans), torch.tensor(dm.rest_joints()))
    smpl = [JOINT_INDEX[k] for k in dm.MATCHED_JOINTS]
    links = [dm.DM_LINKS.index(v) for v in dm.MATCHED_JOINTS.values()]
    err_mm = 1000 * np.linalg.norm(joints.numpy()[:, smpl] - ref[:, links], axis=-1)
    assert err_mm.mean() < 0.1 and err_mm.max() < 1.0, (err_mm.mean(), err_mm.max())


def test_zero_pose_imports_arms_down_and_upright():
    row = np.zeros((1, dm.ROW_LENGTH))
    row[0, 2] = 0.9  # root 0.9 m up (Y-up)
    for start, width in [(4, 4), *dm._ROW_SLOTS.values()]:
        if width == 4:
            row[0, start] = 1.0
    poses, trans = dm.retarget_frames(row)
    # DeepMimic's zero pose faces +X: SMPL root R_z(90) R_x(90); pelvis 0.9 m above the Z-up ground.
    expect_root = Rotation.from_euler("z", 90, degrees=True) * Rotation.from_euler("x", 90, degrees=True)
    assert Rotation.from_rotvec(poses[0, 0]).approx_equal(expect_root, atol=1e-9)
    np.testing.assert_allclose(trans[0], [0, 0, 0.9], atol=1e-12)
    # T-pose compensation: left shoulder turns +X onto -Y (arm down), right shoulder -X onto -Y.
    left = Rotation.from_rotvec(poses[0, JOINT_INDEX["left_shoulder"]])
    np.testing.assert_allclose(left.apply([1.0, 0, 0]), [0, -1, 0], atol=1e-9)
    right = Rotation.from_rotvec(poses[0, JOINT_INDEX["right_shoulder"]])
    np.testing.assert_allclose(right.apply([-1.0, 0, 0]), [0, -1, 0], atol=1e-9)
    others = [
        j for j in range(24) if j not in (0, JOINT_INDEX["left_shoulder"], JOINT_INDEX["right_shoulder"])
    ]
    np.testing.assert_allclose(poses[0, others], 0, atol=1e-9)


def test_knee_and_elbow_axes():
    row = np.zeros((1, dm.ROW_LENGTH))
    for start, width in [(4, 4), *dm._ROW_SLOTS.values()]:
        if width == 4:
            row[0, start] = 1.0
    row[0, 20] = -1.0  # right knee flexed 1 rad (DeepMimic: negative)
    row[0, 43] = 0.5  # left elbow flexed 0.5 rad (DeepMimic: positive)
    poses, _ = dm.retarget_frames(row)
    np.testing.assert_allclose(poses[0, JOINT_INDEX["right_knee"]], [1.0, 0, 0], atol=1e-9)  # +X flexion
    np.testing.assert_allclose(poses[0, JOINT_INDEX["left_elbow"]], [0, -0.5, 0], atol=1e-9)  # about -Y


def test_load_resamples_and_validates(tmp_path):
    walk = dm.load_deepmimic("walk")
    assert walk.num_frames == 39 and walk.fps == 30.0
    assert walk.trans[:, 2].min() > 0.7  # pelvis height, Z up
    fast = dm.load_deepmimic("walk", fps=60)
    assert fast.fps == 60 and fast.num_frames == 2 * 39 - 1
    np.testing.assert_allclose(fast.trans[::2], walk.trans, atol=5e-3)  # 0.03333 s rows vs 1/60 grid
    # one row of the roll clip lasts 0.03267 s, the others 1/60: the rows are placed at their own times
    roll, clip = dm.load_deepmimic("roll"), dm.read_clip("roll")
    _, rows_trans = dm.retarget_frames(clip.frames)
    t6 = 6 / roll.fps  # between row 5 (0.0834 s) and row 6 (0.1160 s)
    expect = [np.interp(t6, clip.times, rows_trans[:, k]) for k in range(3)]
    np.testing.assert_allclose(roll.trans[6], expect, atol=1e-9)
    assert not np.allclose(roll.trans[6], rows_trans[6], atol=1e-4)

    bad = tmp_path / "bad.txt"
    bad.write_text('{"Loop": "wrap", "Frames": [[0.03' + ", 0" * 42 + "]]}")
    with pytest.raises(MoconError, match=r"bad.txt: field 'Frames' frame 0 must have 44 numbers, got 43"):
        dm.read_clip(bad)


def test_smpl_directions_skeleton_error_is_rest_geometry_only():
    """With SMPL's T-pose bone directions (FreeBody's mean rest) and DeepMimic's bone lengths, the
    remaining error is the two skeletons' rigid shape difference: constant over time, a few cm."""
    from mocon.body.free import FreeBody

    rest = dm.smpl_direction_rest(FreeBody().rest_joints(torch.zeros(10)).numpy())
    clip = dm.read_clip("cartwheel")
    pos, _ = dm.clip_forward_kinematics(clip.frames)
    poses, trans = dm.retarget_frames(clip.frames, rest)
    joints, _ = forward_kinematics(torch.tensor(poses), torch.tensor(trans), torch.tensor(rest))
    smpl = [JOINT_INDEX[k] for k in dm.MATCHED_JOINTS]
    links = [dm.DM_LINKS.index(v) for v in dm.MATCHED_JOINTS.values()]
    err_mm = 1000 * np.linalg.norm(joints.numpy()[:, smpl] - pos[:, links] @ Y_UP_TO_Z_UP.T, axis=-1)
    assert err_mm.mean() < 30.0 and err_mm.max() < 60.0
    assert err_mm.std(axis=0).max() < 0.5  # no pose-dependent error: the motion itself is reproduced


def test_retargeted_stance_feet_keep_the_clips_level_orientation():
    """On FreeBody the walk's planted feet keep the clip's orientation: their ankle-to-toe bone is at
    FreeBody's own rest angle below the horizontal (the foot box level), not 7.2 deg steeper as with
    DeepMimic's fixed toe guess (median over the planted frames 18.9 deg, the rest skeleton's 19.4;
    with the guess 26.2)."""
    from mocon.body import load_body_model

    body = load_body_model("free")
    rest = body.rest_joints(body.zero_shape()).detach().numpy()
    m = dm.load_deepmimic("walk", fps=30.0, body=body)
    j = forward_kinematics(torch.as_tensor(m.poses), torch.as_tensor(m.trans), torch.as_tensor(rest))[0]
    j = j.numpy()
    angles = []
    for side in ("left", "right"):
        a, f = JOINT_INDEX[f"{side}_ankle"], JOINT_INDEX[f"{side}_foot"]
        v = j[:, f] - j[:, a]
        speed = np.linalg.norm(np.diff(j[:, f, :2], axis=0), axis=-1) * 30.0
        low = j[1:, f, 2] < j[:, f, 2].min() + 0.01
        ang = np.degrees(np.arctan2(-v[1:, 2], np.linalg.norm(v[1:, :2], axis=-1)))
        angles.append(ang[(speed < 0.05) & low])
    planted = np.concatenate(angles)
    rv = rest[JOINT_INDEX["left_foot"]] - rest[JOINT_INDEX["left_ankle"]]
    rest_angle = np.degrees(np.arctan2(-rv[1], np.hypot(rv[0], rv[2])))
    assert len(planted) > 20
    assert abs(np.median(planted) - rest_angle) < 2.5, (np.median(planted), rest_angle)
