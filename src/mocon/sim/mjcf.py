"""The MuJoCo model (MJCF) of the character (:mod:`mocon.character`) on a terrain (:mod:`mocon.sim.terrain`).

Bodies, joints and frames are the character's (see :mod:`mocon.character.builder`): one body per link,
named after its SMPL joint, a free root at the standing height turned by
:data:`~mocon.character.CANONICAL_TO_WORLD`, ball joints named after the paper's joints, the link's
inertial (mass, inertia at the box centre) and its collision geom (:func:`geom_xml_attrs`). Sites
mark every body and merged joint, and a touch sensor volume surrounds each foot.

PD. Three ``position`` actuators per ball joint with ``gear`` = the joint's x, y, z axes. For a ball
joint MuJoCo defines the actuator length as ``gear . r`` with ``r`` the joint's axis-angle vector and
its velocity as ``gear . w`` with ``w`` the joint's local angular velocity, so each actuator applies
``tau_k = clamp(Kp (target_k - r_k) - Kd w_k, -F, F)`` about axis ``k``, recomputed by MuJoCo at every
240 Hz step (``ctrl`` = the 51-D axis-angle target). This keeps the state exactly the paper's
axis-angle (quaternion <-> axis-angle is exact, no Euler gimbal lock as with 3 hinges per joint). The
force limit is applied per axis (a box), where PyBullet-style code may clamp the norm. Integration is
``implicitfast`` (the Kd term implicit) with joint armature from the config (0.01 kg m^2: the paper's
0.001 kg m^2 links diverge at 240 Hz without it once the torques saturate, see tests/test_character.py).
Standing still needs control: PD to a fixed pose cannot hold the body up (ankle and knee stiffness in
series, ~340 Nm/rad, is below m g h ~ 450 Nm/rad of the inverted pendulum), which is the sampler's job;
the stand test closes a centre-of-mass feedback on the ankle targets at 30 Hz.

Contacts. Friction 0.9 sliding, 0.3 rolling (``condim`` 6); restitution 0 is a critically damped soft
contact (``solref`` = time constant, damping ratio 1). Self-collisions are off, as in PyBullet's
default: character geoms collide with the terrain only (``contype``/``conaffinity`` bits).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mocon.body.skeleton import FEET, JOINT_NAMES
from mocon.character.builder import CANONICAL_TO_WORLD, MERGED_INTO, Character, Link, fitted_capsule
from mocon.errors import MoconError
from mocon.sim.terrain import Plane, _f, _v

# Contact bits: character geoms (2) collide with terrain geoms (1) but not with each other.
CHAR_CONTYPE, CHAR_CONAFFINITY = 2, 1
TERRAIN_CONTYPE, TERRAIN_CONAFFINITY = 1, 2


def geom_xml_attrs(link: Link) -> str:
    """MJCF attributes (type, size, position) of the link's collision geometry."""
    c, h = link.box_center, link.box_half
    if link.geom == "box":
        return f'type="box" pos="{_v(c)}" size="{_v(h)}"'
    if link.geom == "sphere":
        return f'type="sphere" pos="{_v(c)}" size="{_f(float(np.median(h)))}"'
    axis, r, half_len = fitted_capsule(h)
    d = np.zeros(3)
    d[axis] = half_len
    return f'type="capsule" fromto="{_v(c - d)} {_v(c + d)}" size="{_f(r)}"'


def character_mjcf(character: Character, terrain: Any = None, *, name: str = "mocon_character") -> str:
    """The MJCF document of ``character`` on ``terrain`` (a :mod:`mocon.sim.terrain` object, or None for
    a flat floor at z = 0; anything with ``asset_xml()`` and ``worldbody_xml()``)."""
    if terrain is None:
        terrain = Plane()
    conf = character.config
    props, mj = conf["properties"], conf["mujoco"]
    dt = 1.0 / float(props["control_hz"])
    fr = f"{_f(props['lateral_friction'])} {_f(mj['torsional_friction'])} {_f(props['rolling_friction'])}"
    solref = " ".join(_f(x) for x in mj["solref"])
    solimp = " ".join(_f(x) for x in mj["solimp"])
    armature = _f(float(mj["armature"]))
    share = float(mj["damping_share"])
    if not 0.0 <= share <= 1.0:
        raise MoconError(f"character.yaml mujoco.damping_share must be in [0, 1], got {share}")
    children: dict[int, list[Link]] = {}
    for link in character.links[1:]:
        children.setdefault(link.parent, []).append(link)
    margin = float(mj["touch_margin"])

    def body_xml(link: Link, depth: int) -> list[str]:
        pad = "  " * depth
        out: list[str] = []
        if link.kind == "free":
            pos = np.array([0.0, 0.0, character.standing_height])
            out.append(f'{pad}<body name="{link.name}" pos="{_v(pos)}" quat="{_v(CANONICAL_TO_WORLD)}">')
            out.append(f'{pad}  <freejoint name="root"/>')
        else:
            out.append(f'{pad}<body name="{link.name}" pos="{_v(link.offset)}">')
            if link.kind == "ball":
                out.append(
                    f'{pad}  <joint name="{link.joint}" type="ball" armature="{armature}" '
                    f'damping="{_f(share * link.kd)}"/>'
                )
        out.append(
            f'{pad}  <inertial pos="{_v(link.box_center)}" mass="{_f(link.mass)}" '
            f'diaginertia="{_v(link.inertia)}"/>'
        )
        out.append(f'{pad}  <geom name="{link.name}" class="character" {geom_xml_attrs(link)}/>')
        out.append(f'{pad}  <site name="{link.name}" pos="0 0 0" size="0.01"/>')
        for merged, into in MERGED_INTO.items():
            if into == link.smpl:
                off = character.rest_joints[merged] - character.rest_joints[into]
                out.append(f'{pad}  <site name="{JOINT_NAMES[merged]}" pos="{_v(off)}" size="0.01"/>')
        if link.smpl in (7, 8):  # ankles carry the feet: touch sensor volume around the foot box
            foot = JOINT_NAMES[FEET[0] if link.smpl == 7 else FEET[1]]
            out.append(
                f'{pad}  <site name="{foot}_touch" type="box" pos="{_v(link.box_center)}" '
                f'size="{_v(link.box_half + margin)}" rgba="0 1 0 0.2"/>'
            )
        for child in children.get(link.smpl, []):
            out += body_xml(child, depth + 1)
        out.append(f"{pad}</body>")
        return out

    act = []
    for link in character.links:
        if link.kind != "ball":
            continue
        for k, axis in enumerate("xyz"):
            gear = " ".join("1" if i == k else "0" for i in range(6))
            act.append(
                f'    <position name="{link.joint}_{axis}" joint="{link.joint}" gear="{gear}" '
                f'kp="{_f(link.kp)}" kv="{_f((1.0 - share) * link.kd)}" forcerange="{_f(-link.force_limit)} '
                f'{_f(link.force_limit)}"/>'
            )
    sensors = [f'    <touch name="{JOINT_NAMES[f]}_touch" site="{JOINT_NAMES[f]}_touch"/>' for f in FEET]
    lines = [
        f'<mujoco model="{name}">',
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{_f(dt)}" gravity="0 0 {_f(-float(props["gravity"]))}" '
        f'integrator="{mj["integrator"]}" jacobian="{mj["jacobian"]}" solver="{mj["solver"]}" '
        f'iterations="{int(mj["iterations"])}" ls_iterations="{int(mj["ls_iterations"])}" '
        f'cone="{mj["cone"]}" impratio="{_f(float(mj["impratio"]))}"/>',
        "  <default>",
        '    <default class="character">',
        f'      <geom contype="{CHAR_CONTYPE}" conaffinity="{CHAR_CONAFFINITY}" condim="{int(mj["condim"])}" '
        f'friction="{fr}" solref="{solref}" solimp="{solimp}" rgba="0.8 0.6 0.4 1"/>',
        "    </default>",
        '    <default class="terrain">',
        f'      <geom group="1" contype="{TERRAIN_CONTYPE}" conaffinity="{TERRAIN_CONAFFINITY}" '
        f'condim="{int(mj["condim"])}" friction="{fr}" solref="{solref}" solimp="{solimp}" '
        'rgba="0.5 0.5 0.55 1"/>',
        "    </default>",
        "  </default>",
        "  <asset>",
        terrain.asset_xml(),
        "  </asset>",
        "  <worldbody>",
        '    <light name="sun" pos="0 0 5" dir="0 0 -1" directional="true"/>',
        terrain.worldbody_xml(),
        *body_xml(character.links[0], 2),
        "  </worldbody>",
        "  <actuator>",
        *act,
        "  </actuator>",
        "  <sensor>",
        *sensors,
        "  </sensor>",
        "</mujoco>",
    ]
    return "\n".join(line for line in lines if line) + "\n"
