"""PyBullet backend: the paper's simulator configuration, same interface as the MuJoCo backend.

The character (:class:`mocon.character.Character`) becomes a URDF (:func:`character_urdf`) with the
same tree, frames, geometry, masses and the table's inertias (loaded with
``URDF_USE_INERTIA_FROM_FILE``; without it PyBullet derives the inertia from the collision shape):
the pelvis is the floating base, 17 ``spherical`` joints and 2 ``fixed`` wrists, every link frame
the SMPL joint frame (canonical axes, see :mod:`mocon.character.builder`), so a spherical joint's
quaternion is the MuJoCo ball joint's quaternion (xyzw here, wxyz in MuJoCo).

Simulator (supplement, "Properties of the physical character and the physics simulator"):
gravity 9.81, time step 1/240, 10 solver iterations, 2 substeps per step, lateral friction 0.9,
rolling friction 0.3, restitution 0 on every link. PyBullet *combines* the two bodies' coefficients
of a contact (Bullet 3: lateral ``f0 f1``, rolling ``r0 f1 + r1 f0``, restitution ``e0 e1``), so the
terrain gets lateral friction 1, rolling 0, restitution 0 and the contacts see exactly 0.9 / 0.3 / 0.
PyBullet's other defaults are kept as the paper used them (link damping 0.04, joint speed cap 100 rad/s,
no self-collision).

PD (supplement, "Sampling details"): before every one of the frame's 8 steps (240 Hz) the torque of
each spherical joint is recomputed from the simulated state, ``tau = clip(Kp (target - r) - Kd w, -F,
F)`` per axis with ``r`` the joint's axis-angle and ``w`` its angular velocity (both in the child link
frame, as in MuJoCo's ball-joint actuators), and applied in ``TORQUE_CONTROL``. PyBullet's two internal
substeps hold that torque. The default is stable PD (damping on the predicted end-of-step velocity);
its mass matrix is recomputed every step (once per frame let fast light links explode) and it holds
the previous step's contact points of every link carrying a real load as half-weighted constraints,
else a loaded foot is predicted with its own tiny inertia and the ankles get ~20% of their torque
(the body buckles). Note: with 2 substeps ``getContactPoints`` reports about half the normal force
(the standing body shows ~250 N of its 525 N weight; 1 substep shows 536 N).
Pitfalls handled here: the default spherical joint motors (a velocity
motor that fights any torque) are disabled first with zero force; applied torques are consumed by
every ``stepSimulation`` so they are set before each step; ``restoreState`` restores positions,
velocities and the contact cache but not motor settings, so the motors are disabled again after
each restore (:meth:`BulletWorld.restore`).

Exactness. Every candidate starts from ``restoreState`` of a snapshot taken after resetting the
clean world (saved right after loading) to the start state, so a candidate's result does not depend
on what the worker simulated before: the same (state, target) gives bit-identical results on any
worker, in any order, in any split. State -> PyBullet -> state reproduces the 114-D state to rounding
(PyBullet's base frame is the pelvis' centre of mass: position and velocity are shifted by the
inertial offset both ways).

Batches. :class:`PyBulletSimulator` splits the K x N candidates of a frame over a persistent pool of
worker processes (``workers``), each with its own ``DIRECT`` physics client; ``workers=0`` simulates in
the calling process. The end states come back as 114-D states and go through the same vectorised
kinematics as the MuJoCo backend (:class:`mocon.sim.rollout.Kinematics`, built from the character's
MJCF; frames and link offsets are the same), so the :class:`~mocon.sim.rollout.FrameBatch` means the
same thing in both backends. Foot contact: a foot (ankle link) touched the terrain when a contact of
that link carried a normal force above ``touch_threshold`` after any of the frame's steps. A candidate
is invalid when a state turns non-finite or exceeds the speed bounds, as in MuJoCo.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import tempfile
from typing import Any

import numpy as np

from mocon.body.skeleton import MOVABLE_JOINTS
from mocon.errors import MoconError
from mocon.sim.mjcf import character_mjcf
from mocon.sim.rollout import (
    FrameBatch,
    Kinematics,
    compile_model,
    frame_args,
    frame_batch,
    substep_targets,
)
from mocon.sim.state import Q_DIM, STATE_DIM, StateMap, quat_to_matrix

NUM_MOVABLE = len(MOVABLE_JOINTS)
RAW_DIM = 13 + 7 * NUM_MOVABLE  # com pos 3, base quat xyzw 4, com vel 3, base ang vel 3, joints 17 x (4 + 3)
JV = 13 + 4 * NUM_MOVABLE  # where the joint velocities start in a raw state
ANKLES = ("left_ankle", "right_ankle")  # links carrying the feet, in FrameBatch.foot_contact order


# ---------------------------------------------------------------------------------------- URDF
def _f(x: float) -> str:
    return f"{float(x):.9g}"


def _v(v: Any) -> str:
    return " ".join(_f(x) for x in v)


def _geometry_xml(link: Any) -> tuple[str, np.ndarray, np.ndarray]:
    """URDF geometry of a link (as MuJoCo's, :func:`mocon.sim.mjcf.geom_xml_attrs`): xml, origin xyz, rpy."""
    c, h = np.asarray(link.box_center, float), np.asarray(link.box_half, float)
    rpy = np.zeros(3)
    if link.geom == "box":
        return f'<box size="{_v(2 * h)}"/>', c, rpy
    if link.geom == "sphere":
        return f'<sphere radius="{_f(float(np.median(h)))}"/>', c, rpy
    if link.geom == "capsule":
        axis = int(np.argmax(h))
        r = float(min(np.mean([h[k] for k in range(3) if k != axis]), h[axis]))
        half_len = max(float(h[axis]) - r, 1e-4)
        # Bullet's URDF capsule lies along the local z axis; length = distance of the sphere centres.
        if axis == 0:
            rpy = np.array([0.0, np.pi / 2, 0.0])
        elif axis == 1:
            rpy = np.array([np.pi / 2, 0.0, 0.0])
        return f'<capsule radius="{_f(r)}" length="{_f(2 * half_len)}"/>', c, rpy
    raise MoconError(f"character config: joint {link.joint!r} has unknown geometry {link.geom!r}")


def character_urdf(character: Any, name: str = "mocon_character") -> str:
    """The URDF document of ``character``: pelvis base, spherical / fixed joints, table inertias."""
    lines = ['<?xml version="1.0"?>', f'<robot name="{name}">']
    for link in character.links:
        geom, gpos, grpy = _geometry_xml(link)
        ix, iy, iz = (float(x) for x in link.inertia)
        lines += [
            f'  <link name="{link.name}">',
            "    <inertial>",
            f'      <origin xyz="{_v(link.box_center)}" rpy="0 0 0"/>',
            f'      <mass value="{_f(link.mass)}"/>',
            f'      <inertia ixx="{_f(ix)}" ixy="0" ixz="0" iyy="{_f(iy)}" iyz="0" izz="{_f(iz)}"/>',
            "    </inertial>",
            "    <collision>",
            f'      <origin xyz="{_v(gpos)}" rpy="{_v(grpy)}"/>',
            f"      <geometry>{geom}</geometry>",
            "    </collision>",
            "  </link>",
        ]
    from mocon.body.skeleton import JOINT_NAMES

    for link in character.links[1:]:
        kind = "spherical" if link.kind == "ball" else "fixed"
        lines += [
            f'  <joint name="{link.joint}" type="{kind}">',
            f'    <parent link="{JOINT_NAMES[link.parent]}"/>',
            f'    <child link="{link.name}"/>',
            f'    <origin xyz="{_v(link.offset)}" rpy="0 0 0"/>',
            '    <axis xyz="1 0 0"/>',
            "  </joint>",
        ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def terrain_parts(terrain: Any) -> list[dict[str, Any]]:
    """Plain-data description of a :mod:`mocon.sim.terrain` object for the workers."""
    from mocon.sim import terrain as tr

    if terrain is None:
        return [{"kind": "plane", "z": 0.0}]
    if isinstance(terrain, tr.Terrain):
        out: list[dict[str, Any]] = []
        for part in terrain.parts:
            out += terrain_parts(part)
        return out
    if isinstance(terrain, tr.Plane):
        return [{"kind": "plane", "z": float(terrain.z)}]
    if isinstance(terrain, tr.Stairs):
        c, s = np.cos(terrain.yaw), np.sin(terrain.yaw)
        quat = [0.0, 0.0, float(np.sin(terrain.yaw / 2)), float(np.cos(terrain.yaw / 2))]  # xyzw
        out = []
        for i in range(terrain.count):
            top = (i + 1) * terrain.height
            along = (i + 0.5) * terrain.depth
            pos = [terrain.origin[0] + c * along, terrain.origin[1] + s * along, terrain.origin[2] + top / 2]
            half = [terrain.depth / 2, terrain.width / 2, top / 2]
            out.append({"kind": "box", "pos": pos, "quat": quat, "half": half})
        return out
    if isinstance(terrain, tr.Heightfield):
        h = np.asarray(terrain.heights, float)
        rows, cols = h.shape
        return [
            {
                "kind": "heightfield",
                "heights": h,
                "size": tuple(float(x) for x in terrain.size),
                "origin": tuple(float(x) for x in terrain.origin),
            }
        ]
    if isinstance(terrain, tr.MeshTerrain):
        return [{"kind": "mesh", "vertices": terrain.world_vertices(), "faces": np.asarray(terrain.faces)}]
    raise MoconError(f"the PyBullet backend cannot build terrain {type(terrain).__name__}")


# ------------------------------------------------------------------------------ rotations (xyzw)
def _quat_xyzw_to_rotvec(q: np.ndarray) -> np.ndarray:
    """(..., 4) xyzw -> (..., 3) axis-angle, angle in [0, pi] (as mocon.sim.state.quat_to_rotvec)."""
    q = np.where(q[..., 3:4] < 0, -q, q)
    v, w = q[..., :3], q[..., 3]
    s = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(s, w)
    small = s < 1e-8
    n = np.sqrt(w * w + s * s)
    scale = np.where(small, 2.0 / np.where(n > 0, n, 1.0), angle / np.where(small, 1.0, s))
    return v * scale[..., None]


def _rotvec_to_quat_xyzw(r: np.ndarray) -> np.ndarray:
    angle = np.linalg.norm(r, axis=-1)
    small = angle < 1e-8
    k = np.where(small, 0.5 - angle * angle / 48.0, np.sin(angle / 2) / np.where(small, 1.0, angle))
    return np.concatenate([r * k[..., None], np.cos(angle / 2)[..., None]], axis=-1)


# ---------------------------------------------------------------------------------- the world
class BulletWorld:
    """One PyBullet client holding the character on the terrain (lives in a worker process)."""

    def __init__(self, spec: dict[str, Any]):
        import pybullet as p

        self.p = p
        self.spec = spec
        self.cid = p.connect(p.DIRECT)
        c = self.cid
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -float(spec["gravity"]), physicsClientId=c)
        p.setPhysicsEngineParameter(
            fixedTimeStep=float(spec["dt"]),
            numSolverIterations=int(spec["solver_iterations"]),
            numSubSteps=int(spec["num_substeps"]),
            deterministicOverlappingPairs=1,
            physicsClientId=c,
        )
        self.terrain_ids = [self._terrain(part) for part in spec["terrain"]]
        fd, path = tempfile.mkstemp(suffix=".urdf", prefix="mocon_")
        try:
            with os.fdopen(fd, "w") as fh:
                fh.write(spec["urdf"])
            self.body = p.loadURDF(
                path,
                basePosition=[0, 0, 0],
                useFixedBase=False,
                flags=p.URDF_USE_INERTIA_FROM_FILE | p.URDF_MAINTAIN_LINK_ORDER,
                physicsClientId=c,
            )
        finally:
            os.unlink(path)
        index = {}
        for j in range(p.getNumJoints(self.body, physicsClientId=c)):
            info = p.getJointInfo(self.body, j, physicsClientId=c)
            index[info[1].decode()] = (j, info[2])
        self.joints = []
        for jt in MOVABLE_JOINTS:
            j, kind = index.get(jt.name, (-1, -1))
            if kind != p.JOINT_SPHERICAL:
                raise MoconError(f"PyBullet character has no spherical joint {jt.name!r}")
            self.joints.append(j)
        self.ankles = [index[a][0] for a in ANKLES]
        for link in [-1, *range(p.getNumJoints(self.body, physicsClientId=c))]:
            p.changeDynamics(
                self.body,
                link,
                lateralFriction=float(spec["lateral_friction"]),
                rollingFriction=float(spec["rolling_friction"]),
                spinningFriction=0.0,
                restitution=float(spec["restitution"]),
                physicsClientId=c,
            )
        self.kp = np.asarray(spec["kp"], float).reshape(NUM_MOVABLE, 3)
        self.kd = np.asarray(spec["kd"], float).reshape(NUM_MOVABLE, 3)
        self.limit = np.asarray(spec["force_limit"], float).reshape(NUM_MOVABLE, 3)
        self.substeps = int(spec["substeps"])
        self.pd = str(spec.get("pd", "stable"))
        if self.pd not in ("stable", "explicit"):
            raise MoconError(f"PyBullet PD must be 'stable' or 'explicit', got {self.pd!r}")
        self.dt = float(spec["dt"])
        self.blend = float(spec.get("contact_blend", 0.5))
        self.contact_min_force = float(spec.get("contact_min_force", 30.0))
        # calculateMassMatrix orders the DOFs by link index; _link_rank maps that order to ours.
        self._by_link = sorted(self.joints)
        self._link_rank = np.array([self._by_link.index(j) for j in self.joints])
        self._kd_flat = self.kd.reshape(-1)
        self._limit_flat = self.limit.reshape(-1)
        self.ipos = np.asarray(spec["pelvis_ipos"], float)
        self._mass = np.eye(57)
        self._a_inv = np.eye(57)
        self.reset_pd_memory()
        if self.pd == "stable":
            import mujoco

            self._mj_model = mujoco.MjModel.from_xml_string(spec["mjcf"])
            self._mj_data = mujoco.MjData(self._mj_model)
            # PyBullet link index (-1 = base) -> MuJoCo body id, for the contact Jacobians
            names = {-1: p.getBodyInfo(self.body, physicsClientId=c)[0].decode()}
            for j in range(p.getNumJoints(self.body, physicsClientId=c)):
                names[j] = p.getJointInfo(self.body, j, physicsClientId=c)[12].decode()
            self._mj_body = {j: self._mj_model.body(n).id for j, n in names.items()}
            self._qadr = np.array([int(self._mj_model.joint(jt.name).qposadr[0]) for jt in MOVABLE_JOINTS])
            self._qpos = self._mj_model.qpos0.copy()
        self.touch_threshold = float(spec["touch_threshold"])
        self.max_root_speed = float(spec["max_root_speed"])
        self.max_joint_speed = float(spec["max_joint_speed"])
        self.disable_motors()
        self.clean = p.saveState(physicsClientId=c)

    def _terrain(self, part: dict[str, Any]) -> int:
        p, c = self.p, self.cid
        kind = part["kind"]
        pos, quat = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]
        if kind == "plane":
            shape = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c)
            pos = [0.0, 0.0, float(part["z"])]
        elif kind == "box":
            shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=part["half"], physicsClientId=c)
            pos, quat = list(part["pos"]), list(part["quat"])
        elif kind == "heightfield":
            h = np.asarray(part["heights"], float)
            rows, cols = h.shape
            sx, sy = part["size"]
            # Bullet's heightfield: numHeightfieldRows along x (our columns), Columns along y (our
            # rows), data row-major with x fastest; centred on the mid height.
            shape = p.createCollisionShape(
                p.GEOM_HEIGHTFIELD,
                meshScale=[sx / (cols - 1), sy / (rows - 1), 1.0],
                heightfieldData=h.reshape(-1).tolist(),
                numHeightfieldRows=cols,
                numHeightfieldColumns=rows,
                physicsClientId=c,
            )
            ox, oy, oz = part["origin"]
            pos = [ox, oy, oz + 0.5 * (float(h.min()) + float(h.max()))]
        elif kind == "mesh":
            shape = p.createCollisionShape(
                p.GEOM_MESH,
                vertices=np.asarray(part["vertices"], float).tolist(),
                indices=np.asarray(part["faces"], int).reshape(-1).tolist(),
                flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
                physicsClientId=c,
            )
        else:
            raise MoconError(f"unknown terrain part {kind!r}")
        tid = p.createMultiBody(0, shape, basePosition=pos, baseOrientation=quat, physicsClientId=c)
        p.changeDynamics(
            tid,
            -1,
            lateralFriction=float(self.spec["terrain_lateral_friction"]),
            rollingFriction=0.0,
            spinningFriction=0.0,
            restitution=0.0,
            physicsClientId=c,
        )
        return tid

    def close(self) -> None:
        if self.cid is not None:
            self.p.disconnect(physicsClientId=self.cid)
            self.cid = None

    # -- motors and state
    def disable_motors(self) -> None:
        """Switch off PyBullet's default spherical joint motors (zero-force velocity motors)."""
        p = self.p
        p.setJointMotorControlMultiDofArray(
            self.body,
            self.joints,
            p.POSITION_CONTROL,
            targetPositions=[[0.0, 0.0, 0.0, 1.0]] * NUM_MOVABLE,
            targetVelocities=[[0.0, 0.0, 0.0]] * NUM_MOVABLE,
            positionGains=[0.0] * NUM_MOVABLE,
            velocityGains=[1.0] * NUM_MOVABLE,
            forces=[[0.0, 0.0, 0.0]] * NUM_MOVABLE,
            physicsClientId=self.cid,
        )

    def restore(self, state_id: int) -> None:
        """``restoreState`` of a snapshot without contact history, and re-disable the motors.

        restoreState does not restore motor settings, and it does not delete the contact manifolds
        (warm-start impulses) that the snapshot lacks: the body is first lifted out of reach so that
        collision detection drops them. Snapshots are taken before any contact step, so a restored
        state carries no history and a candidate's result does not depend on earlier ones."""
        p, c = self.p, self.cid
        p.resetBasePositionAndOrientation(self.body, [0.0, 0.0, 1e3], [0.0, 0.0, 0.0, 1.0], physicsClientId=c)
        p.performCollisionDetection(physicsClientId=c)
        p.restoreState(state_id, physicsClientId=c)
        self.disable_motors()

    def set_raw(self, raw: np.ndarray, qpos: np.ndarray | None = None) -> None:
        """Reset the clean world to a raw PyBullet state (see :data:`RAW_DIM`); ``qpos``, the same
        configuration in MuJoCo's layout, sets the stable-PD gain (kept from before when None)."""
        p, c, b = self.p, self.cid, self.body
        self.restore(self.clean)
        raw = np.asarray(raw, float)
        p.resetBasePositionAndOrientation(b, raw[0:3].tolist(), raw[3:7].tolist(), physicsClientId=c)
        p.resetBaseVelocity(b, raw[7:10].tolist(), raw[10:13].tolist(), physicsClientId=c)
        quats = raw[13 : 13 + 4 * NUM_MOVABLE].reshape(NUM_MOVABLE, 4).tolist()
        vels = raw[13 + 4 * NUM_MOVABLE :].reshape(NUM_MOVABLE, 3).tolist()
        p.resetJointStatesMultiDof(b, self.joints, quats, vels, physicsClientId=c)
        self._update_pd(qpos)

    def get_raw(self) -> np.ndarray:
        p, c, b = self.p, self.cid, self.body
        pos, orn = p.getBasePositionAndOrientation(b, physicsClientId=c)
        lin, ang = p.getBaseVelocity(b, physicsClientId=c)
        js = p.getJointStatesMultiDof(b, self.joints, physicsClientId=c)
        out = np.empty(RAW_DIM)
        out[0:3], out[3:7], out[7:10], out[10:13] = pos, orn, lin, ang
        out[13 : 13 + 4 * NUM_MOVABLE] = np.array([s[0] for s in js]).reshape(-1)
        out[13 + 4 * NUM_MOVABLE :] = np.array([s[1] for s in js]).reshape(-1)
        return out

    # -- simulation
    def read(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint quaternions (17, 4) xyzw, joint velocities (17, 3) and the MuJoCo ``qvel`` (57,)."""
        p, c, bd = self.p, self.cid, self.body
        _, orn = p.getBasePositionAndOrientation(bd, physicsClientId=c)
        lin, ang = p.getBaseVelocity(bd, physicsClientId=c)
        js = p.getJointStatesMultiDof(bd, self.joints, physicsClientId=c)
        q = np.array([s[0] for s in js])
        w = np.array([s[1] for s in js])
        x, y, z, qw = orn
        rot = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - qw * z), 2 * (x * z + qw * y)],
                [2 * (x * y + qw * z), 1 - 2 * (x * x + z * z), 2 * (y * z - qw * x)],
                [2 * (x * z - qw * y), 2 * (y * z + qw * x), 1 - 2 * (x * x + y * y)],
            ]
        )
        ang = np.asarray(ang)
        qvel = np.empty(57)
        qvel[0:3] = np.asarray(lin) - np.cross(ang, rot @ self.ipos)
        qvel[3:6] = rot.T @ ang
        qvel[6:] = w.reshape(-1)
        return q, w, qvel

    def pd_torques(self, target: np.ndarray) -> np.ndarray:
        """(17, 3) clipped PD torques for a (51,) axis-angle target at the current state."""
        q, w, qvel = self.read()
        e = target.reshape(NUM_MOVABLE, 3) - _quat_xyzw_to_rotvec(q)
        if self.pd == "explicit":
            return np.clip(self.kp * e - self.kd * w, -self.limit, self.limit)
        # stable PD: predicted position error, damping on the predicted end-of-step velocity
        # M (and the contact Jacobians) at the current configuration: taken once per frame, M went
        # stale within the frame on fast light links and the f estimate fed the error back.
        orn = self.p.getBasePositionAndOrientation(self.body, physicsClientId=self.cid)[1]
        self._qpos[3:7] = (orn[3], orn[0], orn[1], orn[2])
        self._qpos[self._qadr[:, None] + np.arange(4)] = q[:, [3, 0, 1, 2]]
        self._set_mass(self._qpos)
        if self._qvel_prev is not None:
            self._f_other = self._mass @ ((qvel - self._qvel_prev) / self.dt)
            self._f_other[6:] -= self._tau_prev
        self._qvel_prev = qvel
        pd = np.zeros(57)
        pd[6:] = (self.kp * (e - self.dt * w) - self.kd * w).reshape(-1)
        x = pd + self._f_other
        qacc = self._a_inv @ x
        if self.contacts:
            # The contact points of the last step as bilateral point constraints, J qacc = 0:
            # qacc_c = A^-1 x - A^-1 J^T (J A^-1 J^T)^+ J A^-1 x. The prediction is the blend
            # qacc_free + blend (qacc_c - qacc_free): without it a loaded foot's DOFs are predicted
            # with the foot's own inertia (the ground's reaction arrives a step late in f), which
            # cancels ~95% of the ankle's PD torque every step. blend <= 0.5 keeps stable PD stable
            # when a contact lets go (predicted mass < 2x the true one), and only links loaded with
            # more than contact_min_force (as reported) count, so brushing contacts do not toggle.
            jac = self._contact_jacobian(self.contacts)
            b = self._a_inv @ jac.T
            s = jac @ b
            qacc -= self.blend * (b @ (np.linalg.pinv(s, rcond=1e-9, hermitian=True) @ (jac @ qacc)))
        tau = np.clip(pd[6:] - self.dt * self._kd_flat * qacc[6:], -self._limit_flat, self._limit_flat)
        self._tau_prev = tau
        return tau.reshape(NUM_MOVABLE, 3)

    def reset_pd_memory(self, f_other: np.ndarray | None = None, contacts: list[Any] | None = None) -> None:
        """Forget the previous step (the start of a candidate); ``f_other`` is the external-force
        estimate for its first step (default 0), ``contacts`` its active contact points."""
        self._qvel_prev = None
        self._tau_prev = np.zeros(3 * NUM_MOVABLE)
        self._f_other = np.zeros(57) if f_other is None else f_other.copy()
        self.contacts = [] if contacts is None else list(contacts)

    def _contact_jacobian(self, contacts: list[tuple[int, tuple[float, float, float]]]) -> np.ndarray:
        """(3 n, 57) translational Jacobians of the contact points (link, world point on the link),
        at the frame's start configuration (MuJoCo model, same tree and frames)."""
        import mujoco

        m, d = self._mj_model, self._mj_data
        out = np.zeros((3 * len(contacts), 57))
        for i, (link, pos) in enumerate(contacts):
            mujoco.mj_jac(m, d, out[3 * i : 3 * i + 3], None, np.asarray(pos, float), self._mj_body[link])
        return out

    def probe_external(self, state_id: int, target: np.ndarray) -> tuple[np.ndarray, list[Any]]:
        """The joint-space external force at saved state ``state_id``, from one probe step towards
        ``target`` (then the state is restored): the first-step estimate of stable PD. The frame
        probes with the start's own pose, so the estimate does not depend on the candidates."""
        if self.pd == "explicit":
            return np.zeros(57), []
        self.restore(state_id)
        self.reset_pd_memory()
        self.step(target)
        contacts = list(self.contacts)
        self.pd_torques(target)  # measures f from the probe step
        f = self._f_other.copy()
        self.restore(state_id)
        return f, contacts

    def mass_matrix(self, qpos: np.ndarray) -> np.ndarray:
        """(57, 57) joint-space mass matrix at MuJoCo configuration ``qpos`` (free joint first, then
        the 51 joint DOFs in target order), from the MuJoCo model of the same character without
        armature: its dynamics equal PyBullet's to rounding (tests), while PyBullet's own
        ``calculateMassMatrix`` disagrees with its simulation for links whose centre of mass is off
        the joint (it counts the offset twice)."""
        import mujoco

        d = self._mj_data
        d.qpos[:] = qpos
        mujoco.mj_kinematics(self._mj_model, d)
        mujoco.mj_comPos(self._mj_model, d)
        mujoco.mj_crb(self._mj_model, d)
        out = np.zeros((57, 57))
        mujoco.mj_fullM(self._mj_model, d, out)
        return out

    def _update_pd(self, qpos: np.ndarray | None) -> None:
        """Stable PD (after Tan et al. 2011) at ``qpos``: the torque is ``tau = P - dt Kd qacc`` with ``P =
        Kp (target - r - dt w) - Kd w`` and the step's predicted acceleration ``qacc = (M + dt Kd)^-1
        (P + f)``, where ``f`` (gravity, contacts, Coriolis, in joint space) is estimated from the
        previous step's acceleration, ``f = M qacc_prev - tau_prev`` (0 at a candidate's first step).
        ``M`` is recomputed at every step's configuration (:meth:`pd_torques`). The contact points of
        loaded links after the previous step enter the prediction as half-weighted constraints."""
        self.reset_pd_memory()
        if self.pd == "explicit" or qpos is None:
            return
        self._set_mass(qpos)

    def _set_mass(self, qpos: np.ndarray) -> None:
        self._mass = self.mass_matrix(qpos)
        a = self._mass.copy()
        a[6:, 6:] += self.dt * np.diag(self._kd_flat)
        self._a_inv = np.linalg.inv(a)

    def step(self, target: np.ndarray) -> tuple[bool, bool]:
        """One 240 Hz control step towards ``target``; returns (left, right) foot contact."""
        p, c = self.p, self.cid
        tau = self.pd_torques(target)
        p.setJointMotorControlMultiDofArray(
            self.body, self.joints, p.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=c
        )
        p.stepSimulation(physicsClientId=c)
        left = right = False
        points: dict[int, list[Any]] = {}
        load: dict[int, float] = {}
        for cp in p.getContactPoints(bodyA=self.body, physicsClientId=c):
            if cp[9] > 0.0:
                points.setdefault(cp[3], []).append((cp[3], cp[5]))
                load[cp[3]] = load.get(cp[3], 0.0) + cp[9]
            if cp[9] > self.touch_threshold:
                if cp[3] == self.ankles[0]:
                    left = True
                elif cp[3] == self.ankles[1]:
                    right = True
        self.contacts = [
            pt for link, pts in points.items() if load[link] > self.contact_min_force for pt in pts
        ]
        return left, right

    def run(
        self, starts: np.ndarray, qpos: np.ndarray, index: np.ndarray, targets: np.ndarray
    ) -> dict[str, np.ndarray]:
        """Simulate one frame for each candidate ``i``: start ``starts[index[i]]`` (raw; ``qpos[index[i]]``
        in MuJoCo's layout), target ``targets[i, j]`` at control step ``j`` (B, substeps, 51).

        Returns raw end states (B, RAW_DIM), foot contact (B, 2) and valid (B,).
        """
        p, c = self.p, self.cid
        b = len(index)
        raw = np.empty((b, RAW_DIM))
        contact = np.zeros((b, 2), dtype=bool)
        valid = np.ones(b, dtype=bool)
        saved: dict[int, int] = {}
        f_start: dict[int, tuple[np.ndarray, list[Any]]] = {}
        try:
            for i in range(b):
                k = int(index[i])
                if k not in saved:
                    self.set_raw(starts[k], qpos[k])
                    saved[k] = p.saveState(physicsClientId=c)
                    hold = _quat_xyzw_to_rotvec(starts[k][13:JV].reshape(NUM_MOVABLE, 4)).reshape(-1)
                    f_start[k] = self.probe_external(saved[k], hold)
                self.restore(saved[k])
                self.reset_pd_memory(*f_start[k])
                for j in range(self.substeps):
                    left, right = self.step(targets[i, j])
                    contact[i, 0] |= left
                    contact[i, 1] |= right
                    lin, ang = p.getBaseVelocity(self.body, physicsClientId=c)
                    vmax = max(abs(x) for x in lin)
                    wmax = max(abs(x) for x in ang)
                    if not (vmax <= self.max_root_speed and wmax <= self.max_joint_speed):
                        valid[i] = False
                        break
                raw[i] = self.get_raw()
                jv = raw[i, 13 + 4 * NUM_MOVABLE :]
                if not (np.isfinite(raw[i]).all() and np.abs(jv).max() <= self.max_joint_speed):
                    valid[i] = False
        finally:
            for sid in saved.values():
                p.removeState(sid, physicsClientId=c)
        return {"raw": raw, "contact": contact, "valid": valid}


def _mjcf_without_armature(character: Any) -> str:
    """The character's MJCF with zero joint armature (PyBullet has none): the stable-PD mass matrix."""
    import copy
    import dataclasses

    conf = copy.deepcopy(character.config)
    conf["mujoco"]["armature"] = 0.0
    return character_mjcf(dataclasses.replace(character, config=conf))


# ------------------------------------------------------------------------------- worker pool
_WORLD: BulletWorld | None = None


def _worker_init(spec: dict[str, Any]) -> None:
    global _WORLD
    _WORLD = BulletWorld(spec)


def _worker_run(args: tuple[np.ndarray, ...]) -> dict[str, np.ndarray]:
    if _WORLD is None:
        raise MoconError("PyBullet worker has no world")
    return _WORLD.run(*args)


def _split(b: int, parts: int) -> list[slice]:
    edges = np.linspace(0, b, parts + 1).round().astype(int)
    return [slice(int(lo), int(hi)) for lo, hi in zip(edges[:-1], edges[1:], strict=True) if hi > lo]


class PyBulletSimulator:
    """A character on a terrain in PyBullet, with a persistent pool of worker processes.

    Same interface as :class:`mocon.sim.rollout.Simulator` (see :mod:`mocon.sim.backend`). Use as a
    context manager (or call :meth:`close`) to stop the workers.

    Args:
        workers: worker processes (each its own physics client); 0 simulates in this process.
        start_method: multiprocessing start method of the pool ("forkserver", "fork", "spawn").
    """

    name = "pybullet"

    def __init__(
        self,
        character: Any,
        terrain: Any = None,
        *,
        workers: int = 0,
        pd: str = "stable",
        start_method: str = "forkserver",
    ):
        self.character = character
        conf = character.config
        props, mj = conf["properties"], conf["mujoco"]
        self.substeps = int(props["substeps"])
        self.dt = 1.0 / float(props["control_hz"])
        # MuJoCo model of the same character: only for the 114-D <-> qpos bookkeeping and the
        # vectorised kinematics (identical tree and frames), never simulated.
        self.model = compile_model(character)
        self.map = StateMap(self.model)
        self.kin = Kinematics(self.model)
        pelvis = character.links[0]
        self._ipos = np.asarray(pelvis.box_center, float)  # pelvis COM in the pelvis frame
        kp, kd, lim = [], [], []
        for jt in MOVABLE_JOINTS:
            row = conf["joints"][jt.name]
            kp += [float(row["kp"])] * 3
            kd += [float(row["kd"])] * 3
            lim += [float(row["force_limit"])] * 3
        self.spec: dict[str, Any] = {
            "urdf": character_urdf(character),
            "mjcf": _mjcf_without_armature(character),
            "pelvis_ipos": [float(x) for x in character.links[0].box_center],
            "terrain": terrain_parts(terrain),
            "gravity": float(props["gravity"]),
            "dt": self.dt,
            "solver_iterations": int(props["pybullet_solver_iterations"]),
            "num_substeps": int(props["pybullet_num_substeps"]),
            "lateral_friction": float(props["lateral_friction"]),
            "rolling_friction": float(props["rolling_friction"]),
            "restitution": float(props["restitution"]),
            "terrain_lateral_friction": 1.0,
            "kp": kp,
            "kd": kd,
            "force_limit": lim,
            "substeps": self.substeps,
            "pd": pd,
            "contact_blend": 0.5,
            "contact_min_force": 30.0,
            "touch_threshold": float(mj["touch_threshold"]),
            "max_root_speed": float(mj["max_root_speed"]),
            "max_joint_speed": float(mj["max_joint_speed"]),
        }
        self.workers = max(0, int(workers))
        self._world: BulletWorld | None = None
        self._pool: Any = None
        if self.workers > 0:
            ctx = mp.get_context(start_method)
            if start_method == "forkserver":
                ctx.set_forkserver_preload([__name__])
            self._pool = ctx.Pool(self.workers, initializer=_worker_init, initargs=(self.spec,))
        else:
            self._world = BulletWorld(self.spec)
        self._closed = False

    # -- lifecycle
    def close(self) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None
        if self._world is not None:
            self._world.close()
            self._world = None
        self._closed = True

    def __enter__(self) -> PyBulletSimulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def world(self) -> BulletWorld:
        """The in-process world (``workers=0``), for tests and inspection."""
        if self._world is None:
            raise MoconError("this PyBullet simulator runs in worker processes (workers > 0)")
        return self._world

    # -- states
    def standing_state(self) -> np.ndarray:
        """(114,) the rest pose standing on z = 0 at the origin, at rest (as the MuJoCo backend)."""
        return self.map.from_mujoco(self.model.qpos0, np.zeros(self.model.nv))

    def to_raw(self, states: np.ndarray) -> np.ndarray:
        """(..., 114) states -> (..., RAW_DIM) PyBullet states (base COM frame, xyzw quaternions)."""
        s = np.asarray(states, dtype=np.float64)
        if s.shape[-1] != STATE_DIM:
            raise MoconError(f"a character state has {STATE_DIM} values, got {s.shape[-1]}")
        qpos, _ = self.map.to_mujoco(s)
        lead = s.shape[:-1]
        out = np.empty(lead + (RAW_DIM,))
        quat = qpos[..., 3:7]  # wxyz
        off = np.einsum("...ij,j->...i", quat_to_matrix(quat), self._ipos)
        w = s[..., Q_DIM + 3 : Q_DIM + 6]
        out[..., 0:3] = s[..., 0:3] + off
        out[..., 3:7] = quat[..., [1, 2, 3, 0]]
        out[..., 7:10] = s[..., Q_DIM : Q_DIM + 3] + np.cross(w, off)
        out[..., 10:13] = w
        jq = qpos[..., self.map.joint_qpos]  # (..., 17, 4) wxyz
        out[..., 13 : 13 + 4 * NUM_MOVABLE] = jq[..., [1, 2, 3, 0]].reshape(lead + (4 * NUM_MOVABLE,))
        out[..., 13 + 4 * NUM_MOVABLE :] = s[..., Q_DIM + 6 :]
        return out

    def from_raw(self, raw: np.ndarray) -> np.ndarray:
        """(..., RAW_DIM) PyBullet states -> (..., 114)."""
        r = np.asarray(raw, dtype=np.float64)
        lead = r.shape[:-1]
        quat = r[..., [6, 3, 4, 5]]  # wxyz
        quat = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
        off = np.einsum("...ij,j->...i", quat_to_matrix(quat), self._ipos)
        w = r[..., 10:13]
        qpos = np.empty(lead + (self.model.nq,))
        qvel = np.zeros(lead + (self.model.nv,))
        qpos[..., 0:3] = r[..., 0:3] - off
        qpos[..., 3:7] = quat
        jq = r[..., 13 : 13 + 4 * NUM_MOVABLE].reshape(lead + (NUM_MOVABLE, 4))
        qpos[..., self.map.joint_qpos] = jq[..., [3, 0, 1, 2]]
        out = self.map.from_mujoco(qpos, qvel)
        out[..., Q_DIM : Q_DIM + 3] = r[..., 7:10] - np.cross(w, off)
        out[..., Q_DIM + 3 : Q_DIM + 6] = w
        out[..., Q_DIM + 6 :] = r[..., 13 + 4 * NUM_MOVABLE :]
        return out

    def set_state(self, state: np.ndarray) -> None:
        """Put the in-process world (``workers=0``) in a 114-D state."""
        self.world.set_raw(self.to_raw(state), self.map.to_mujoco(state)[0])

    def get_state(self) -> np.ndarray:
        """The in-process world's 114-D state."""
        return self.from_raw(self.world.get_raw())

    # -- simulation
    def frame(
        self, states: np.ndarray, targets: np.ndarray, *, start_targets: np.ndarray | None = None
    ) -> FrameBatch:
        """Simulate one sampling frame for every (start state, target) pair.

        Args:
            states: (K, 114) start states (or (114,) for K = 1).
            targets: (K, N, 51) axis-angle joint targets, or (N, 51) shared by every start state.
            start_targets: (K, 51) targets in force when the frame starts: the target ramps from
                them to ``targets`` over the frame (:func:`~mocon.sim.rollout.substep_targets`).
        """
        if self._closed:
            raise MoconError("simulator is closed")
        s, t = frame_args(states, targets, 3 * NUM_MOVABLE)
        k = s.shape[0]
        n = t.shape[1]
        b = k * n
        starts = self.to_raw(s)
        qpos, _ = self.map.to_mujoco(s)
        index = np.repeat(np.arange(k), n)
        flat = substep_targets(t, start_targets, self.substeps).reshape(b, self.substeps, t.shape[2])
        flat = np.ascontiguousarray(flat)
        if self._pool is None:
            res = self.world.run(starts, qpos, index, flat)
        else:
            chunks = _split(b, self.workers)
            parts = self._pool.map(
                _worker_run, [(starts, qpos, index[sl], flat[sl]) for sl in chunks], chunksize=1
            )
            res = {key: np.concatenate([r[key] for r in parts]) for key in ("raw", "contact", "valid")}
        return self._frame_batch(res["raw"], res["contact"], res["valid"], k, n)

    def _frame_batch(
        self, raw: np.ndarray, contact: np.ndarray, valid: np.ndarray, k: int, n: int
    ) -> FrameBatch:
        if not valid.all():
            # Invalid candidates get a finite placeholder (the rest pose at rest), as in MuJoCo.
            raw = raw.copy()
            raw[~valid] = self.to_raw(self.standing_state())
        state = self.from_raw(raw)
        qpos, qvel = self.map.to_mujoco(state)
        return frame_batch(state, qpos, qvel, self.kin(qpos, qvel), contact, valid, k, n)
