import copy

import mujoco
import numpy as np
import pybullet as p
import pytest

from conftest import stand
from mocon.body.skeleton import MOVABLE_JOINTS
from mocon.character import build_character, character_config
from mocon.errors import MoconError
from mocon.sim import Simulator, compile_model
from mocon.sim.backend import SimBackend, make_simulator
from mocon.sim.pybullet_backend import RAW_DIM, BulletWorld, PyBulletSimulator, character_urdf

JV = 13 + 4 * len(MOVABLE_JOINTS)  # joint velocities in a raw PyBullet state


@pytest.fixture(scope="module")
def pb(char):
    with PyBulletSimulator(char) as sim:
        yield sim


def _random_states(n, seed=0, height=1.0):
    rng = np.random.default_rng(seed)
    s = np.zeros((n, 114))
    s[:, 0:3] = rng.normal(size=(n, 3)) + [0, 0, height]
    rot = rng.normal(scale=0.6, size=(n, 18, 3))
    s[:, 3:57] = rot.reshape(n, 54)
    s[:, 57:] = rng.normal(scale=1.0, size=(n, 57))
    return s


def test_model_is_the_papers_configuration(pb, tmp_path_factory):
    w = pb.world
    c = w.cid
    links = [-1, *range(p.getNumJoints(w.body, physicsClientId=c))]
    infos = [p.getDynamicsInfo(w.body, j, physicsClientId=c) for j in links]
    assert sum(i[0] for i in infos) == pytest.approx(53.5, abs=1e-9)
    for i in infos:  # friction, restitution
        assert (i[1], i[6], i[5]) == pytest.approx((0.9, 0.3, 0.0))
    # inertia from the URDF file = the shapes' inertia, what PyBullet itself derives from the
    # collision shapes when it ignores the file's (the public SamCon / paper configuration); for
    # capsules Bullet takes the box around the capsule, we take the solid capsule
    path = tmp_path_factory.mktemp("urdf") / "c.urdf"
    path.write_text(character_urdf(pb.character))
    derived = p.loadURDF(str(path), flags=p.URDF_MAINTAIN_LINK_ORDER, physicsClientId=c)
    own = [p.getDynamicsInfo(derived, j, physicsClientId=c) for j in links]
    geoms = [link.geom for link in pb.character.links]
    assert len(geoms) == len(infos)
    for i, j, geom in zip(infos, own, geoms, strict=True):
        if geom == "capsule":
            ratio = np.sort(j[2]) / np.sort(i[2])
            assert (ratio > 1.0).all() and (ratio < 2.0).all()
        else:
            assert np.sort(i[2]) == pytest.approx(np.sort(j[2]), rel=1e-4)
    assert max(max(i[2]) for i in infos) > 0.05  # a thigh, not the table's 0.001 placeholder
    p.removeBody(derived, physicsClientId=c)
    kinds = [p.getJointInfo(w.body, j, physicsClientId=c)[2] for j in links[1:]]
    assert kinds.count(p.JOINT_SPHERICAL) == 17 and kinds.count(p.JOINT_FIXED) == 2
    eng = p.getPhysicsEngineParameters(physicsClientId=c)
    assert eng["fixedTimeStep"] == pytest.approx(1 / 240)
    assert (eng["numSolverIterations"], eng["numSubSteps"]) == (10, 2)
    assert eng["gravityAccelerationZ"] == pytest.approx(-9.81)
    ground = p.getDynamicsInfo(w.terrain_ids[0], -1, physicsClientId=c)
    assert (ground[1], ground[6], ground[5]) == pytest.approx((1.0, 0.0, 0.0))  # friction multiplies


def test_state_round_trip_and_kinematics_match_mujoco(pb):
    s = _random_states(20)
    np.testing.assert_allclose(pb.from_raw(pb.to_raw(s)), s, atol=1e-12, rtol=0)
    m = pb.model
    d = mujoco.MjData(m)
    w = pb.world
    for st in s[:5]:
        pb.set_state(st)
        np.testing.assert_allclose(pb.get_state(), st, atol=1e-12, rtol=0)
        qpos, qvel = pb.map.to_mujoco(st)
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(m, d)
        for j in range(p.getNumJoints(w.body, physicsClientId=w.cid)):
            name = p.getJointInfo(w.body, j, physicsClientId=w.cid)[12].decode()
            ls = p.getLinkState(w.body, j, computeLinkVelocity=1, physicsClientId=w.cid)
            b = m.body(name).id
            np.testing.assert_allclose(ls[0], d.xipos[b], atol=1e-9)  # centre of mass
            np.testing.assert_allclose(ls[4], d.xpos[b], atol=1e-6)  # link frame (float32 offsets)
            v6 = np.zeros(6)
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, v6, 0)
            np.testing.assert_allclose(ls[7], v6[:3], atol=1e-9)  # world angular velocity


def test_torque_dynamics_equal_mujoco_without_armature(body):
    """A unit torque on a joint DOF in the air: PyBullet's velocity change = MuJoCo's M^-1 tau dt."""
    conf = copy.deepcopy(character_config())
    conf["mujoco"]["armature"] = 0.0
    ch = build_character(body, config=conf)
    with PyBulletSimulator(ch) as sim:
        w = sim.world
        p.setGravity(0, 0, 0, physicsClientId=w.cid)
        p.setPhysicsEngineParameter(numSubSteps=1, fixedTimeStep=1e-4, physicsClientId=w.cid)
        for link in range(-1, 19):
            p.changeDynamics(w.body, link, linearDamping=0, angularDamping=0, physicsClientId=w.cid)
        s = _random_states(1, seed=3, height=2.0)[0]
        s[57:] = 0.0
        m = compile_model(ch)
        d = mujoco.MjData(m)
        d.qpos[:] = sim.map.to_mujoco(s)[0]
        mujoco.mj_forward(m, d)
        full = np.zeros((57, 57))
        mujoco.mj_fullM(m, d, full)
        inv = np.linalg.inv(full)
        for dof in (0, 4, 7, 30, 50):
            sim.set_state(s)
            tau = np.zeros(51)
            tau[dof] = 1.0
            p.setJointMotorControlMultiDofArray(
                w.body, w.joints, p.TORQUE_CONTROL, forces=tau.reshape(17, 3).tolist(), physicsClientId=w.cid
            )
            p.stepSimulation(physicsClientId=w.cid)
            acc = sim.get_state()[57 + 6 :] / 1e-4
            np.testing.assert_allclose(
                acc, inv[6:, 6:] @ tau, rtol=1e-6, atol=1e-6 * np.abs(inv[6:, 6:]).max()
            )


def test_save_restore_is_exact_and_order_free(pb):
    s = pb.standing_state()
    s[57 + 6 :] += np.random.default_rng(0).normal(scale=0.3, size=51)
    t = np.random.default_rng(1).uniform(-0.4, 0.4, size=(4, 51))
    a = pb.frame(s, t)
    b = pb.frame(s, t[::-1])  # other order, the world carries another history
    np.testing.assert_array_equal(a.state[0], b.state[0, ::-1])
    np.testing.assert_array_equal(a.foot_contact[0], b.foot_contact[0, ::-1])
    # two start states in one batch: each candidate equals its single-state run
    s2 = np.stack([s, _random_states(1, seed=5)[0]])
    c = pb.frame(s2, np.stack([t[:2], t[2:]]))
    np.testing.assert_array_equal(c.state[0], a.state[0, :2])
    np.testing.assert_array_equal(pb.frame(s2[1], t[2:]).state[0], c.state[1])


def test_process_pool_gives_the_same_batch(char, pb):
    s = pb.standing_state()
    t = np.random.default_rng(2).uniform(-0.3, 0.3, size=(5, 51))
    ref = pb.frame(s, t)
    with make_simulator("pybullet", char, workers=2) as sim:
        got = sim.frame(s, t)
    np.testing.assert_array_equal(got.state, ref.state)
    np.testing.assert_array_equal(got.valid, ref.valid)


def test_restore_state_keeps_motor_settings(pb):
    """Pitfall: restoreState leaves whatever motor was set after saveState; BulletWorld.restore
    switches the default motors off again."""
    w = pb.world
    s = pb.standing_state()
    s[2] += 1.0
    pb.set_state(s)
    sid = p.saveState(physicsClientId=w.cid)
    tau = np.zeros((17, 3))
    tau[0, 0] = 50.0

    def push() -> float:
        for _ in range(4):
            p.setJointMotorControlMultiDofArray(
                w.body, w.joints, p.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=w.cid
            )
            p.stepSimulation(physicsClientId=w.cid)
        return float(w.get_raw()[JV])

    free = push()
    p.setJointMotorControlMultiDof(  # a motor switched on after the snapshot
        w.body,
        w.joints[0],
        p.POSITION_CONTROL,
        targetPosition=[0, 0, 0, 1],
        force=[200, 200, 200],
        physicsClientId=w.cid,
    )
    p.restoreState(sid, physicsClientId=w.cid)
    held = push()
    w.restore(sid)
    again = push()
    p.removeState(sid, physicsClientId=w.cid)
    assert abs(held) < 0.5 * abs(free)  # plain restoreState: the motor still fights the torque
    assert again == free  # restore(): motors off, bit-identical


def test_default_motors_must_be_disabled(pb):
    """Pitfall: PyBullet's default spherical motors resist applied torques."""

    class KeepMotors(BulletWorld):
        def disable_motors(self) -> None:
            pass

    raw = KeepMotors(pb.spec)
    s = pb.standing_state()
    s[2] += 1.0
    speeds = []
    for w in (pb.world, raw):
        w.set_raw(pb.to_raw(s))
        tau = np.zeros((17, 3))
        tau[0, 0] = 50.0
        for _ in range(8):
            p.setJointMotorControlMultiDofArray(
                w.body, w.joints, p.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=w.cid
            )
            p.stepSimulation(physicsClientId=w.cid)
        speeds.append(abs(float(w.get_raw()[JV])))
    raw.close()
    assert speeds[1] < 0.1 * speeds[0]


def test_explicit_pd_diverges_stable_pd_does_not(char):
    """The paper's gains on its 0.001 kg m^2 links are beyond explicit PD's stability at 240 Hz."""
    s = np.zeros(114)
    t = np.random.default_rng(0).uniform(-0.5, 0.5, size=(4, 51))
    out = {}
    for pd in ("explicit", "stable"):
        with PyBulletSimulator(char, pd=pd) as sim:
            s = sim.standing_state()
            s[2] += 2.0
            fb = sim.frame(s, t)
            out[pd] = (fb.valid.mean(), np.abs(fb.state[..., 57:]).max())
    assert out["explicit"][0] < 1.0 or out["explicit"][1] > 90.0  # hits PyBullet's 100 rad/s cap
    assert out["stable"][0] == 1.0 and out["stable"][1] < 30.0


def test_stands_under_pd_like_mujoco(char, pb):
    """5 s as in test_character. Needs the contact term of the stable-PD prediction: without it the
    ankles got ~20% of their PD torque and the body buckled after ~1.3 s."""
    with Simulator(char) as mj:
        h_mj = stand(mj, 5.0)
    h_pb = stand(pb, 5.0)
    assert h_mj.min() > 0.9 * char.standing_height
    assert h_pb.min() > 0.9 * char.standing_height


def test_falls_without_gains_like_mujoco(body, char):
    conf = copy.deepcopy(character_config())
    for row in conf["joints"].values():
        if row["kp"] is not None:
            row["kp"] = row["kd"] = 0.0
    limp = build_character(body, config=conf)
    with Simulator(limp) as mj, PyBulletSimulator(limp) as pbl:
        for sim in (mj, pbl):
            assert stand(sim, 1.5)[-1] < 0.5 * char.standing_height


def test_short_horizon_close_to_mujoco(char, pb):
    """Same start, same targets: after 0.2 s the joints are within a few centimetres (not equal:
    MuJoCo adds joint armature and soft contacts)."""
    s = pb.standing_state()
    t = np.random.default_rng(4).uniform(-0.2, 0.2, size=(3, 51))
    with Simulator(char) as mj:
        a, b = np.repeat(s[None], 3, 0), np.repeat(s[None], 3, 0)
        for _ in range(6):
            fa = pb.frame(a, t[:, None])
            fb = mj.frame(b, t[:, None])
            a, b = fa.state[:, 0], fb.state[:, 0]
        rest = mj.frame(s, np.zeros((1, 51))).joints
    err = np.linalg.norm(fa.joints - fb.joints, axis=-1)
    move = np.linalg.norm(fb.joints - rest, axis=-1)
    assert err.mean() < 0.05 and err.max() < 0.15
    assert move.mean() > err.mean()  # the targets moved the body more than the backends disagree


def test_factory_and_protocol(char, pb):
    assert isinstance(pb, SimBackend)
    with make_simulator("mujoco", char, workers=1) as mj:
        assert isinstance(mj, SimBackend)
        fb = mj.frame(mj.standing_state(), np.zeros((2, 51)))
    got = pb.frame(pb.standing_state(), np.zeros((2, 51)))
    assert got.shape == fb.shape == (1, 2) and got.state.shape == fb.state.shape
    assert got.qpos.shape == fb.qpos.shape and got.foot_contact.all()
    assert RAW_DIM == 13 + 7 * 17
    with pytest.raises(MoconError, match="unknown simulator"):
        make_simulator("bullet3", char)
    with pytest.raises(MoconError, match="targets"):
        pb.frame(pb.standing_state(), np.zeros((2, 50)))
