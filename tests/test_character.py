import copy
import re

import mujoco
import numpy as np
import pytest

from conftest import stand
from mocon.body.skeleton import JOINT_NAMES, MOVABLE_JOINTS, PHYSICAL_JOINTS
from mocon.character import build_character, character_config
from mocon.cli import main
from mocon.errors import MoconError
from mocon.sim import Simulator, compile_model
from mocon.sim.mjcf import character_mjcf


def _config(inertia=None, **mujoco_overrides):
    conf = copy.deepcopy(character_config())
    conf["mujoco"].update(mujoco_overrides)
    if inertia is not None:
        conf["inertia"] = inertia
    return conf


def test_model_matches_the_paper_tables(char):
    m = compile_model(char)
    assert (m.nv, m.nq, m.nu) == (57, 75, 51)
    assert float(m.body_mass.sum()) == pytest.approx(53.5, abs=1e-9)
    joints = [m.joint(i).name for i in range(m.njnt)]
    assert joints == ["root"] + [j.name for j in MOVABLE_JOINTS]  # MuJoCo order = 51-D target order
    bodies = {m.body(i).name for i in range(m.nbody)}
    assert {JOINT_NAMES[j.smpl] for j in PHYSICAL_JOINTS} | {"pelvis"} <= bodies
    conf = character_config()
    for i in range(m.nu):
        joint = m.actuator(i).name.rsplit("_", 1)[0]
        assert m.actuator_gainprm[i, 0] == conf["joints"][joint]["kp"]
        # Kd shared between the actuator's kv and the joint's passive damping (mujoco.damping_share)
        damping = m.dof_damping[m.jnt_dofadr[m.actuator_trnid[i, 0]]]
        assert -m.actuator_biasprm[i, 2] + damping == pytest.approx(conf["joints"][joint]["kd"])
        assert m.actuator_forcerange[i, 1] == conf["joints"][joint]["force_limit"]
    # rest pose stands on the floor: feet touch z = 0 without penetrating
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert d.ncon > 0 and min(d.contact[i].dist for i in range(d.ncon)) > -1e-9


def test_shapes_change_bones_not_mass(body):
    a = build_character(body, np.r_[1.0, np.zeros(body.num_betas - 1)])
    b = build_character(body, np.r_[-1.0, 0.5, np.zeros(body.num_betas - 2)])
    assert np.abs(a.bone_lengths() - b.bone_lengths()).max() > 0.01
    for ch in (a, b):
        assert float(compile_model(ch).body_mass.sum()) == pytest.approx(53.5, abs=1e-9)


def _stand(char, seconds=5.0):
    with Simulator(char) as sim:
        return stand(sim, seconds)


def test_stands_five_seconds_under_pd(char):
    h = _stand(char)
    assert h.min() > 0.9 * char.standing_height


def test_falls_without_gains(body):
    conf = copy.deepcopy(character_config())
    for row in conf["joints"].values():
        if row["kp"] is not None:
            row["kp"] = row["kd"] = 0.0
    h = _stand(build_character(body, config=conf), seconds=2.0)
    assert h[-1] < 0.5 * build_character(body).standing_height


def _max_speed_in_free_fall(ch, trials=(0, 1)) -> float:
    """In the air (no contacts) step to random targets 0.5 rad away (PD torques saturate at the
    force limits) for 1 s: the largest joint speed, inf when the simulation diverges."""
    m = compile_model(ch)
    worst = 0.0
    for trial in trials:
        d = mujoco.MjData(m)
        d.qpos[2] = 30.0
        d.ctrl[:] = np.random.default_rng(trial).uniform(-0.5, 0.5, m.nu)
        for _ in range(240):
            mujoco.mj_step(m, d)
            worst = max(worst, float(np.abs(d.qvel[6:]).max()))
            if not np.isfinite(worst) or worst > 1e4:
                return np.inf
    return worst


def test_link_inertia_is_the_shapes_as_mujoco_computes_it(body, char):
    """The builder's analytic box / sphere / capsule inertia equals MuJoCo's ``inertiafromgeom`` for
    the same geometry and mass (what PyBullet's loadURDF does with the paper's placeholder 0.001)."""
    xml = character_mjcf(char).replace('autolimits="true"/>', 'autolimits="true" inertiafromgeom="true"/>')
    for link in char.links:
        xml = xml.replace(f'<geom name="{link.name}" ', f'<geom name="{link.name}" mass="{link.mass}" ')
    xml = re.sub(r"\s*<inertial [^>]*/>", "", xml)
    from_geom = mujoco.MjModel.from_xml_string(xml)
    ours = compile_model(char)
    assert {link.geom for link in char.links} == {"box", "sphere", "capsule"}
    np.testing.assert_allclose(np.sort(ours.body_inertia, 1), np.sort(from_geom.body_inertia, 1), atol=1e-9)
    assert ours.body_inertia[1:].max() > 0.05  # a 5 kg thigh, not 0.001
    # a number in the config is the placeholder diagonal on every link
    flat = compile_model(build_character(body, config=_config(inertia=0.001)))
    np.testing.assert_allclose(flat.body_inertia[1:], 0.001)


def test_placeholder_inertia_diverges_at_240hz_shape_inertia_does_not(body):
    """The paper's gains on 0.001 kg m^2 links diverge at 240 Hz without joint armature; with the
    shapes' inertia they do not, and armature 0.01 tames the placeholder."""
    assert _max_speed_in_free_fall(build_character(body, config=_config(0.001, armature=0.0))) == np.inf
    assert _max_speed_in_free_fall(build_character(body, config=_config(0.001, armature=0.01))) < 60.0
    assert _max_speed_in_free_fall(build_character(body, config=_config("shape", armature=0.0))) < 60.0


def _ankle_speeds_in_the_air(ch, steps=12) -> np.ndarray:
    """|w| of the left ankle's flexion (rad/s) per step of a character in the air, no gravity, whose
    ankle starts at 10 rad/s with every PD target at the current pose: Kd w alone saturates the
    ankle's 100 N m limit."""
    m = compile_model(ch)
    m.opt.gravity[:] = 0.0
    d = mujoco.MjData(m)
    d.qpos[2] = 30.0
    dof = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "left_ankle")]
    d.qvel[dof] = 10.0
    out = []
    for _ in range(steps):
        mujoco.mj_step(m, d)
        out.append(d.qvel[dof])
    return np.array(out)


def test_saturated_damping_chatters_unless_shared_with_the_joint(body):
    """With all of Kd in the clamped actuator, MuJoCo integrates the saturated damping explicitly and
    the foot flips between about +-10 rad/s every step for ever; half of Kd as joint damping (implicit)
    brings it to rest within a few steps."""
    chatter = _ankle_speeds_in_the_air(build_character(body, config=_config(damping_share=0.0)))
    assert (np.abs(chatter[-4:]) > 5.0).all() and (np.sign(chatter[1:]) != np.sign(chatter[:-1])).all()
    settled = _ankle_speeds_in_the_air(build_character(body, config=_config(damping_share=0.5)))
    assert np.abs(settled[-4:]).max() < 0.5
    with pytest.raises(MoconError, match="damping_share"):
        compile_model(build_character(body, config=_config(damping_share=1.5)))


def test_cli_writes_a_loadable_model(tmp_path, capsys):
    out = tmp_path / "char.xml"
    assert main(["character", "--shape", "0.5,-1", "--body", "free", "-o", str(out)]) == 0
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.nv == 57 and float(m.body_mass.sum()) == pytest.approx(53.5)
    assert "mass=53.5" in capsys.readouterr().out
    assert main(["character", "--shape", "x", "-o", str(out)]) == 2
