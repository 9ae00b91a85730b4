import numpy as np
import pytest

from mocon.body import load_body_model
from mocon.body.skeleton import END_EFFECTORS
from mocon.character import build_character
from mocon.errors import MoconError
from mocon.sim import Simulator
from mocon.sim.rollout import geodesic_ctrl, substep_targets


@pytest.fixture(scope="module")
def sim():
    with Simulator(build_character(load_body_model("free")), nthread=2) as s:
        yield s


def _starts(sim, k=2, seed=0):
    rng = np.random.default_rng(seed)
    s = np.repeat(sim.standing_state()[None], k, axis=0)
    s[1:, 57 + 6 :] += rng.normal(scale=0.5, size=(k - 1, 51))
    s[1:, 0] += 0.3
    return s


def test_rollout_is_bit_identical_to_serial_stepping(sim):
    rng = np.random.default_rng(1)
    starts = _starts(sim)
    targets = rng.normal(scale=0.2, size=(2, 6, 51))
    warm = rng.normal(size=(2, sim.model.nv))
    for ws in (None, warm):
        fb = sim.frame(starts, targets, warmstart=ws)
        for k in range(2):
            for n in (0, 5):
                ref = sim.serial_frame(starts[k], targets[k, n], None if ws is None else ws[k])
                nq = sim.model.nq
                assert np.array_equal(fb.qpos[k, n], ref[1 : 1 + nq])
                assert np.array_equal(fb.qvel[k, n], ref[1 + nq :])


def test_thread_count_does_not_change_results(sim):
    targets = np.random.default_rng(2).normal(scale=0.2, size=(2, 8, 51))
    fb2 = sim.frame(_starts(sim), targets)
    with Simulator(sim.character, nthread=0) as serial:
        fb0 = serial.frame(_starts(sim), targets)
    assert np.array_equal(fb0.state, fb2.state)


def test_ramped_targets_reach_the_target_at_the_frame_end(sim):
    """A ramp from the target itself is the held target; a ramp from rest moves the joint less than
    the held step does within the same frame, and the controls are the line between the two."""
    rng = np.random.default_rng(3)
    starts = _starts(sim)
    targets = rng.normal(scale=0.3, size=(2, 4, 51))
    held = sim.frame(starts, targets)
    same = sim.frame(starts, targets, start_targets=targets[:, 0])
    assert np.array_equal(held.state[:, 0], same.state[:, 0])
    assert not np.array_equal(held.state[:, 1], same.state[:, 1])
    ctrl = substep_targets(targets, np.zeros((2, 51)), sim.substeps)  # (2, 4, 8, 51)
    np.testing.assert_allclose(ctrl[:, :, -1], targets)
    np.testing.assert_allclose(ctrl[:, :, 3], targets * 4 / sim.substeps)
    still = np.repeat(sim.standing_state()[None], 2, axis=0)
    knee = np.zeros((2, 1, 51))
    knee[:, 0, 3] = 1.0  # left knee flexion target 1 rad from a resting knee at 0
    step = sim.frame(still, knee).state[:, 0, 6 + 3]
    ramp = sim.frame(still, knee, start_targets=np.zeros((2, 51))).state[:, 0, 6 + 3]
    assert np.all(ramp > 0) and np.all(ramp < 0.7 * step)
    with pytest.raises(MoconError, match="start targets"):
        sim.frame(starts, targets, start_targets=np.zeros((3, 51)))


def test_frame_batch_contents(sim):
    starts = _starts(sim, k=3)
    starts[2] = sim.standing_state()
    starts[2, 2] += 1.0  # in the air, at rest
    fb = sim.frame(starts, np.zeros((4, 51)))
    assert fb.shape == (3, 4)
    assert fb.state.shape == (3, 4, 114) and fb.joints.shape == (3, 4, 24, 3)
    assert fb.joint_vel.shape == (3, 4, 24, 3) and fb.com.shape == fb.com_vel.shape == (3, 4, 3)
    np.testing.assert_array_equal(fb.end_effectors, fb.joints[:, :, list(END_EFFECTORS)])
    assert fb.valid.all()
    assert fb.foot_contact[0].all() and not fb.foot_contact[2].any()
    # falling freely for one frame: the centre of mass follows gravity
    dt = sim.substeps * sim.dt
    assert fb.com_vel[2, 0, 2] == pytest.approx(-9.81 * dt, rel=1e-6)
    # the 24 joints sit on the 114-D state's root position
    np.testing.assert_allclose(fb.joints[:, :, 0], fb.state[:, :, 0:3], atol=1e-15)


def test_angular_momentum_is_kept_in_flight_and_changed_on_the_ground(sim):
    """In the air no PD torque changes the body's spin about its centre of mass (the limbs move, the
    centroidal angular momentum of FrameBatch.ang_mom stays); a body pushing on the ground changes it."""
    rng = np.random.default_rng(5)
    air = _starts(sim, k=2)
    air[:, 2] += 2.0
    air[:, 57 + 3 : 57 + 6] = [0.5, -1.0, 0.3]  # the root spinning
    start = sim.kin(*sim.map.to_mujoco(air))["ang_mom"]
    targets = rng.normal(scale=0.1, size=(2, 3, 51))
    fb = sim.frame(air, targets)
    assert fb.valid.all()
    moved = np.abs(fb.state[:, :, 6:57] - air[:, None, 6:57]).max()
    assert moved > 0.05  # the joints did move
    assert np.abs(start).max() > 0.15
    # kept to the integrator's error (and the joints' armature, which no body carries): 1 % here
    np.testing.assert_allclose(fb.ang_mom, np.repeat(start[:, None], 3, axis=1), atol=4e-3)
    ground = _starts(sim, k=2)
    fb = sim.frame(ground, targets)
    before = sim.kin(*sim.map.to_mujoco(ground))["ang_mom"]
    assert np.abs(fb.ang_mom - before[:, None]).max() > 0.02


def test_exploded_candidates_are_flagged(sim, capfd, caplog):
    """Blown-up candidates are flagged invalid; MuJoCo's warning about them goes to the debug log, not
    the terminal."""
    starts = _starts(sim, k=2)
    starts[1, 57 + 6 :] = 1e3  # absurd joint speeds
    targets = np.zeros((2, 3, 51))
    targets[0, 1] = np.nan  # a broken target
    capfd.readouterr()
    with caplog.at_level("DEBUG", logger="mocon.sim.rollout"):
        fb = sim.frame(starts, targets)
    assert fb.valid[0, 0] and fb.valid[0, 2]
    assert not fb.valid[0, 1] and not fb.valid[1].any()
    assert np.isfinite(fb.state).all() and np.isfinite(fb.joints).all()
    out = capfd.readouterr()
    assert "QACC" not in out.out + out.err
    assert any("QACC" in r.getMessage() for r in caplog.records)


def test_bad_shapes_are_refused(sim):
    from mocon.errors import MoconError

    with pytest.raises(MoconError):
        sim.frame(np.zeros((2, 100)), np.zeros((3, 51)))
    with pytest.raises(MoconError):
        sim.frame(_starts(sim), np.zeros((3, 50)))


def test_geodesic_ctrl_turns_the_start_pose_onto_the_target():
    """c - theta_0 is the local rotation from the start pose to the target: R(theta_0) exp(c - theta_0)
    = R(theta_bar) for every joint and control step, also at the large angles of hanging arms."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(3)
    start = rng.uniform(-1.2, 1.2, size=(4, 51))
    target = start[:, None] + rng.normal(scale=0.4, size=(4, 8, 51))
    c = geodesic_ctrl(target, start)
    theta0 = np.broadcast_to(start[:, None], target.shape).reshape(-1, 3)
    turned = Rotation.from_rotvec(theta0) * Rotation.from_rotvec(c.reshape(-1, 3) - theta0)
    want = Rotation.from_rotvec(target.reshape(-1, 3))
    assert np.allclose((turned.inv() * want).magnitude(), 0.0, atol=1e-9)
    # the rotation-vector difference is not that rotation at these angles
    assert np.abs(c - target).max() > 0.1


def test_geodesic_pd_pushes_a_joint_along_its_local_error():
    """MuJoCo's ball-joint position actuator with the geodesic control applies its torque along the
    local rotation error (the joint's own frame); with the plain target rotation vector it is tens of
    degrees off when the joint is far from its rest (an arm hanging from the T-pose)."""
    import mujoco
    from scipy.spatial.transform import Rotation

    from mocon.body.skeleton import MOVABLE_JOINTS

    character = build_character(load_body_model("free"))
    with Simulator(character, nthread=0) as sim:
        m = sim.model
        d = mujoco.MjData(m)
        state = sim.standing_state()
        j = [i for i, jt in enumerate(MOVABLE_JOINTS) if jt.name == "right_shoulder"][0]
        pose = np.array([0.3, 0.2, 1.4])  # arm down and forward
        state[6 + 3 * j : 9 + 3 * j] = pose
        local = np.array([0.0, 0.3, 0.0])  # the error in the joint's frame
        target = state[6:57].copy()
        target[3 * j : 3 * j + 3] = (Rotation.from_rotvec(pose) * Rotation.from_rotvec(local)).as_rotvec()
        angles = {}
        for name, ctrl in (("rotvec", target), ("geodesic", geodesic_ctrl(target[None], state[6:57])[0])):
            qpos, qvel = sim.map.to_mujoco(state)
            d.qpos[:], d.qvel[:] = qpos, qvel
            d.ctrl[:] = ctrl
            mujoco.mj_forward(m, d)
            tau = d.actuator_force[3 * j : 3 * j + 3]
            cos = tau @ local / (np.linalg.norm(tau) * np.linalg.norm(local))
            angles[name] = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        assert angles["geodesic"] < 1.0, angles
        assert angles["rotvec"] > 20.0, angles
