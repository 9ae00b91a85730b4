"""The character state ``s = (q, qdot)``, 114-D, and its exact conversions.

Layout (supplement, "Sampling details")::

    q    (57) = root position (3, world, metres) | root rotation (3, axis-angle, world from the
                canonical body frame) | 17 joint rotations (51, axis-angle, SMPL local, in the order
                of skeleton.MOVABLE_JOINTS)
    qdot (57) = root linear velocity (3, world) | root angular velocity (3, world) | 17 joint angular
                velocities (51, each in its child link's frame, MuJoCo's ball-joint velocity)

MuJoCo's ``qpos`` (75) holds the root position, the root quaternion (wxyz) and 17 joint quaternions;
``qvel`` (57) the root linear velocity (world), root angular velocity (*body* frame) and the joints'
local angular velocities. The only non-identity maps are quaternion <-> axis-angle (angle taken in
[0, pi]) and the root angular velocity's frame change ``w_world = R_root w_body``: both exact up to
rounding, so state -> MuJoCo -> state reproduces the state to ~1e-15 (for rotations given with
angles in [0, pi]; a longer axis-angle comes back as the equivalent one in that range).

Body-model pose. The character's bodies carry SMPL's joint frames (see :mod:`mocon.character.builder`),
so its pose *is* the SMPL pose: ``poses[0]`` = root rotation, ``poses[MOVABLE_SMPL]`` = the 17 joint
rotations, the fixed joints (feet, wrists, hands) identity, and ``trans = root position - J_0`` (the
rest pelvis position, because SMPL places the pelvis at ``J_0 + trans``).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from mocon.body.skeleton import MOVABLE_JOINTS, MOVABLE_SMPL, NUM_JOINTS
from mocon.errors import MoconError

Q_DIM = 57
STATE_DIM = 2 * Q_DIM  # 114
NUM_MOVABLE = len(MOVABLE_JOINTS)  # 17


# ---------------------------------------------------------------- rotations (vectorised, numpy)
def quat_to_rotvec(quat: np.ndarray) -> np.ndarray:
    """(..., 4) wxyz quaternions -> (..., 3) axis-angle with angle in [0, pi] (input need not be unit)."""
    q = np.asarray(quat, dtype=np.float64)
    q = np.where(q[..., :1] < 0, -q, q)
    w, v = q[..., 0], q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(s, w)
    n = np.sqrt(w * w + s * s)
    # angle / s, with its limit 2 / |q| for s -> 0 (series of 2 atan2(s, w) / s about s = 0).
    small = s < 1e-8
    safe_s = np.where(small, 1.0, s)
    scale = np.where(small, 2.0 / np.where(n > 0, n, 1.0) * (1.0 - (s / n) ** 2 / 3.0), angle / safe_s)
    return v * scale[..., None]


def rotvec_to_quat(rotvec: np.ndarray) -> np.ndarray:
    """(..., 3) axis-angle -> (..., 4) unit wxyz quaternions."""
    r = np.asarray(rotvec, dtype=np.float64)
    angle = np.linalg.norm(r, axis=-1)
    half = angle / 2
    small = angle < 1e-8
    # sin(angle/2) / angle, with its series 1/2 - angle^2/48 for small angles.
    k = np.where(small, 0.5 - angle * angle / 48.0, np.sin(half) / np.where(small, 1.0, angle))
    return np.concatenate([np.cos(half)[..., None], r * k[..., None]], axis=-1)


def quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    """(..., 4) wxyz quaternions (normalised here) -> (..., 3, 3) rotation matrices."""
    q = np.asarray(quat, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, 0] = 2 * (x * z - w * y)
    out[..., 2, 1] = 2 * (y * z + w * x)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def rotvec_to_matrix(rotvec: np.ndarray) -> np.ndarray:
    return quat_to_matrix(rotvec_to_quat(rotvec))


# ---------------------------------------------------------------- the state map
class StateMap:
    """Index bookkeeping between the 114-D state and a character model's ``qpos``/``qvel``."""

    def __init__(self, model: mujoco.MjModel):
        root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "root")
        if root < 0 or model.jnt_type[root] != mujoco.mjtJoint.mjJNT_FREE:
            raise MoconError("model has no free joint named 'root': not a mocon character")
        self.nq, self.nv = int(model.nq), int(model.nv)
        self.root_qpos = int(model.jnt_qposadr[root])
        self.root_qvel = int(model.jnt_dofadr[root])
        qadr, vadr = [], []
        for j in MOVABLE_JOINTS:
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j.name)
            if jid < 0 or model.jnt_type[jid] != mujoco.mjtJoint.mjJNT_BALL:
                raise MoconError(f"model has no ball joint named {j.name!r}: not a mocon character")
            qadr.append(int(model.jnt_qposadr[jid]))
            vadr.append(int(model.jnt_dofadr[jid]))
        # (17, 4) qpos indices of each joint quaternion, (51,) qvel indices in target order.
        self.joint_qpos = np.array(qadr)[:, None] + np.arange(4)
        self.joint_qvel = (np.array(vadr)[:, None] + np.arange(3)).reshape(-1)
        if 7 + self.joint_qpos.size != self.nq or 6 + self.joint_qvel.size != self.nv:
            raise MoconError(f"model has nq={self.nq}, nv={self.nv}; a mocon character has 75, 57")

    def from_mujoco(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """(..., nq), (..., nv) -> (..., 114)."""
        qpos = np.asarray(qpos, dtype=np.float64)
        qvel = np.asarray(qvel, dtype=np.float64)
        r = self.root_qpos
        root_quat = qpos[..., r + 3 : r + 7]
        out = np.empty(qpos.shape[:-1] + (STATE_DIM,))
        out[..., 0:3] = qpos[..., r : r + 3]
        out[..., 3:6] = quat_to_rotvec(root_quat)
        out[..., 6:Q_DIM] = quat_to_rotvec(qpos[..., self.joint_qpos]).reshape(qpos.shape[:-1] + (51,))
        v = self.root_qvel
        out[..., Q_DIM : Q_DIM + 3] = qvel[..., v : v + 3]
        w_body = qvel[..., v + 3 : v + 6]
        out[..., Q_DIM + 3 : Q_DIM + 6] = np.einsum("...ij,...j->...i", quat_to_matrix(root_quat), w_body)
        out[..., Q_DIM + 6 :] = qvel[..., self.joint_qvel]
        return out

    def to_mujoco(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(..., 114) -> qpos (..., nq), qvel (..., nv)."""
        s = np.asarray(state, dtype=np.float64)
        if s.shape[-1] != STATE_DIM:
            raise MoconError(f"a character state has {STATE_DIM} values, got {s.shape[-1]}")
        lead = s.shape[:-1]
        qpos = np.empty(lead + (self.nq,))
        qvel = np.empty(lead + (self.nv,))
        r, v = self.root_qpos, self.root_qvel
        root_quat = rotvec_to_quat(s[..., 3:6])
        qpos[..., r : r + 3] = s[..., 0:3]
        qpos[..., r + 3 : r + 7] = root_quat
        qpos[..., self.joint_qpos] = rotvec_to_quat(s[..., 6:Q_DIM].reshape(lead + (NUM_MOVABLE, 3)))
        qvel[..., v : v + 3] = s[..., Q_DIM : Q_DIM + 3]
        rot_t = np.swapaxes(quat_to_matrix(root_quat), -1, -2)
        qvel[..., v + 3 : v + 6] = np.einsum("...ij,...j->...i", rot_t, s[..., Q_DIM + 3 : Q_DIM + 6])
        qvel[..., self.joint_qvel] = s[..., Q_DIM + 6 :]
        return qpos, qvel


# ---------------------------------------------------------------- body-model pose
def state_to_pose(state: np.ndarray, rest_pelvis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., 114 or 57) states -> SMPL poses (..., 24, 3) and trans (..., 3).

    ``rest_pelvis`` is the body model's rest pelvis position ``J_0`` (canonical frame) for the shape.
    """
    s = np.asarray(state, dtype=np.float64)
    lead = s.shape[:-1]
    poses = np.zeros(lead + (NUM_JOINTS, 3))
    poses[..., 0, :] = s[..., 3:6]
    poses[..., list(MOVABLE_SMPL), :] = s[..., 6:Q_DIM].reshape(lead + (NUM_MOVABLE, 3))
    trans = s[..., 0:3] - np.asarray(rest_pelvis, dtype=np.float64)
    return poses, trans


def pose_to_q(poses: np.ndarray, trans: np.ndarray, rest_pelvis: np.ndarray) -> np.ndarray:
    """SMPL poses (..., 24, 3) and trans (..., 3) -> q (..., 57); rotations of fixed joints are dropped."""
    p = np.asarray(poses, dtype=np.float64)
    lead = p.shape[:-2]
    q = np.empty(lead + (Q_DIM,))
    q[..., 0:3] = np.asarray(trans, dtype=np.float64) + np.asarray(rest_pelvis, dtype=np.float64)
    q[..., 3:6] = p[..., 0, :]
    q[..., 6:] = p[..., list(MOVABLE_SMPL), :].reshape(lead + (3 * NUM_MOVABLE,))
    return q


def _relative_angular_velocity(r0: np.ndarray, r1: np.ndarray, dt: float, local: bool) -> np.ndarray:
    """Angular velocity taking rotation r0 to r1 (axis-angle, (..., 3)) in dt: body or world frame."""
    m0, m1 = rotvec_to_matrix(r0), rotvec_to_matrix(r1)
    rel = np.swapaxes(m0, -1, -2) @ m1 if local else m1 @ np.swapaxes(m0, -1, -2)
    from scipy.spatial.transform import Rotation

    flat = rel.reshape(-1, 3, 3)
    w = Rotation.from_matrix(flat).as_rotvec().reshape(rel.shape[:-2] + (3,))
    return w / dt


def motion_states(poses: np.ndarray, trans: np.ndarray, fps: float, rest_pelvis: np.ndarray) -> np.ndarray:
    """(T, 114) states along a kinematic motion, velocities by forward finite differences (the last
    frame repeats the previous velocity; a single frame gets zero velocity)."""
    q = pose_to_q(poses, trans, rest_pelvis)
    t = q.shape[0]
    out = np.zeros((t, STATE_DIM))
    out[:, :Q_DIM] = q
    if t < 2:
        return out
    dt = 1.0 / fps
    qd = np.empty((t - 1, Q_DIM))
    qd[:, 0:3] = (q[1:, 0:3] - q[:-1, 0:3]) / dt
    qd[:, 3:6] = _relative_angular_velocity(q[:-1, 3:6], q[1:, 3:6], dt, local=False)
    j0 = q[:-1, 6:].reshape(t - 1, NUM_MOVABLE, 3)
    j1 = q[1:, 6:].reshape(t - 1, NUM_MOVABLE, 3)
    qd[:, 6:] = _relative_angular_velocity(j0, j1, dt, local=True).reshape(t - 1, -1)
    out[:-1, Q_DIM:] = qd
    out[-1, Q_DIM:] = qd[-1]
    return out


def states_to_motion(states: np.ndarray, character: Any, fps: float, contacts: np.ndarray | None = None):
    """A :class:`mocon.motion.Motion` of the simulated states (T, 114), in the character's body model."""
    from mocon.motion import Motion

    poses, trans = state_to_pose(states, character.rest_joints[0])
    return Motion(
        poses=poses,
        trans=trans,
        shape=character.shape,
        fps=fps,
        body_model=character.body_model,
        contacts=contacts,
        source="<simulation>",
    )
