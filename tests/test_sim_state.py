import mujoco
import numpy as np
import pytest
import torch

from mocon.body import load_body_model
from mocon.character import build_character
from mocon.motion import Motion
from mocon.sim import Kinematics, StateMap, compile_model, motion_states, state_to_pose, states_to_motion
from mocon.sim.state import quat_to_rotvec, rotvec_to_quat


@pytest.fixture(scope="module")
def setup():
    body = load_body_model("free")
    ch = build_character(body, np.r_[0.7, np.zeros(body.num_betas - 1)])
    return body, ch, compile_model(ch)


def _random_states(model, n, seed=0):
    rng = np.random.default_rng(seed)
    s = np.zeros((n, 114))
    s[:, 0:3] = rng.normal(size=(n, 3))
    rot = rng.normal(scale=0.8, size=(n, 18, 3))
    norm = np.linalg.norm(rot, axis=-1, keepdims=True)
    s[:, 3:57] = np.where(norm > 3.1, rot / norm * 3.1, rot).reshape(n, 54)  # canonical: angle < pi
    s[:, 57:] = rng.normal(scale=2.0, size=(n, 57))
    s[0, 6:9] = [1e-10, 0, 0]  # tiny and near-pi rotations
    s[1, 9:12] = [0, np.pi - 1e-6, 0]
    return s


def test_rotvec_quat_round_trip():
    r = np.random.default_rng(1).normal(size=(100, 3))
    r = (
        r
        / np.linalg.norm(r, axis=1, keepdims=True)
        * np.random.default_rng(2).uniform(0, np.pi - 1e-3, (100, 1))
    )
    r[0] = 0.0
    r[1] = [1e-12, -2e-12, 0]
    np.testing.assert_allclose(quat_to_rotvec(rotvec_to_quat(r)), r, atol=1e-14, rtol=0)
    np.testing.assert_allclose(quat_to_rotvec(-rotvec_to_quat(r)), r, atol=1e-14, rtol=0)  # double cover


def test_state_round_trip_is_exact(setup):
    _, _, model = setup
    sm = StateMap(model)
    s = _random_states(model, 50)
    qpos, qvel = sm.to_mujoco(s)
    assert qpos.shape == (50, 75) and qvel.shape == (50, 57)
    np.testing.assert_allclose(sm.from_mujoco(qpos, qvel), s, atol=1e-13, rtol=0)
    # and MuJoCo agrees on what the state means: root angular velocity is world-frame
    d = mujoco.MjData(model)
    d.qpos[:], d.qvel[:] = qpos[3], qvel[3]
    mujoco.mj_forward(model, d)
    pelvis = model.body("pelvis").id
    v6 = np.zeros(6)
    mujoco.mj_objectVelocity(model, d, mujoco.mjtObj.mjOBJ_BODY, pelvis, v6, 0)
    np.testing.assert_allclose(v6[:3], s[3, 60:63], atol=1e-12)
    np.testing.assert_allclose(d.xpos[pelvis], s[3, 0:3], atol=1e-15)


def test_kinematics_matches_mujoco(setup):
    _, _, model = setup
    sm, kin = StateMap(model), Kinematics(model)
    qpos, qvel = sm.to_mujoco(_random_states(model, 4, seed=3))
    out = kin(qpos, qvel)
    d = mujoco.MjData(model)
    for i in range(4):
        d.qpos[:], d.qvel[:] = qpos[i], qvel[i]
        mujoco.mj_forward(model, d)
        mujoco.mj_subtreeVel(model, d)
        pelvis = model.body("pelvis").id
        np.testing.assert_allclose(out["com"][i], d.subtree_com[pelvis], atol=1e-12)
        np.testing.assert_allclose(out["com_vel"][i], d.subtree_linvel[pelvis], atol=1e-12)
        mass = model.body_subtreemass[pelvis]
        np.testing.assert_allclose(out["ang_mom"][i], d.subtree_angmom[pelvis] / mass, atol=1e-10)
        for j, name in enumerate(("pelvis", "left_foot", "right_hand", "head")):
            sid = model.site(name).id
            jj = [0, 10, 23, 15][j]
            np.testing.assert_allclose(out["joints"][i, jj], d.site_xpos[sid], atol=1e-12)
            v6 = np.zeros(6)
            mujoco.mj_objectVelocity(model, d, mujoco.mjtObj.mjOBJ_SITE, sid, v6, 0)
            np.testing.assert_allclose(out["joint_vel"][i, jj], v6[3:], atol=1e-12)


def test_pose_is_the_body_model_pose(setup):
    """The simulated joints are the body model's joints for the exported pose (same frames)."""
    body, ch, model = setup
    s = _random_states(model, 3, seed=4)
    qpos, qvel = StateMap(model).to_mujoco(s)
    poses, trans = state_to_pose(s, ch.rest_joints[0])
    out = body(torch.as_tensor(poses), torch.as_tensor(trans), torch.as_tensor(ch.shape))
    sim_joints = Kinematics(model)(qpos, qvel)["joints"]
    np.testing.assert_allclose(out.joints.numpy(), sim_joints, atol=1e-9)
    m = states_to_motion(s, ch, fps=30.0)
    assert isinstance(m, Motion) and m.num_frames == 3 and m.body_model == "free"
    np.testing.assert_array_equal(m.poses[:, [10, 11, 20, 21, 22, 23]], 0.0)


def test_motion_states_velocities(setup):
    _, ch, _ = setup
    t = np.arange(5) / 30.0
    poses = np.zeros((5, 24, 3))
    poses[:, 0] = [np.pi / 2, 0, 0]
    poses[:, 4, 0] = 0.3 * t * 30  # left knee at 0.3 rad per frame = 9 rad/s about x
    trans = np.stack([t, 0 * t, 0 * t], axis=1)
    s = motion_states(poses, trans, 30.0, ch.rest_joints[0])
    np.testing.assert_allclose(s[:, 57:60], [[1.0, 0, 0]] * 5, atol=1e-12)
    np.testing.assert_allclose(s[:, 57 + 6 + 3], 9.0, atol=1e-9)  # left knee is joint 1 of the 17
    np.testing.assert_allclose(s[:, 0:3] - trans, ch.rest_joints[0] + 0 * trans, atol=1e-15)
