"""Heading-invariant inputs and targets of the prior networks.

A state in the world frame depends on where the character stands and which way it faces; what the
correction should be does not. Every quantity the networks see is therefore expressed in the *heading
frame* of the start state ``s_{t-1}``: origin at its root projected on the ground (z kept), rotated
about the vertical by minus its heading (the yaw of the body's facing direction, SMPL canonical +Z,
in the Z-up world). Joint rotations are local and unaffected.

    state (114)      -> root pos, root rot, root lin vel, root ang vel in the heading frame; joints as is
    reference q (57) -> the reference root pose in the same frame (relative to s_{t-1}); joints as is
    joints (24, 3)   -> world positions mapped into the same frame
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from mocon.sim.state import Q_DIM

INPUT_DIM = 114 + 57  # encoder input: canonical state and reference pose
FACING = np.array([0.0, 0.0, 1.0])  # SMPL canonical forward


def heading_frame(states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(B, 114) states -> origin (B, 3) (z = 0) and the (B, 3, 3) rotation world -> heading frame."""
    s = np.atleast_2d(states)
    fwd = Rotation.from_rotvec(s[:, 3:6]).apply(FACING)
    yaw = np.arctan2(fwd[:, 1], fwd[:, 0])
    rot = Rotation.from_euler("z", -yaw[:, None]).as_matrix()
    origin = s[:, 0:3].copy()
    origin[:, 2] = 0.0
    return origin, rot


def _root_rot(rot: np.ndarray, rotvec: np.ndarray) -> np.ndarray:
    return (Rotation.from_matrix(rot) * Rotation.from_rotvec(rotvec)).as_rotvec()


def canonical_state(states: np.ndarray, origin: np.ndarray, rot: np.ndarray) -> np.ndarray:
    s = np.array(np.atleast_2d(states), dtype=np.float64)
    out = s.copy()
    out[:, 0:3] = np.einsum("bij,bj->bi", rot, s[:, 0:3] - origin)
    out[:, 3:6] = _root_rot(rot, s[:, 3:6])
    out[:, Q_DIM : Q_DIM + 3] = np.einsum("bij,bj->bi", rot, s[:, Q_DIM : Q_DIM + 3])
    out[:, Q_DIM + 3 : Q_DIM + 6] = np.einsum("bij,bj->bi", rot, s[:, Q_DIM + 3 : Q_DIM + 6])
    return out


def canonical_joints(joints: np.ndarray, origin: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """(B, 24, 3) world joints -> (B, 24, 3) in the heading frame of the start states."""
    return np.einsum("bij,bkj->bki", rot, np.asarray(joints) - origin[:, None, :])


def encoder_input(states: np.ndarray, ref_q: np.ndarray) -> np.ndarray:
    """(B, 114) start states and (B, 57) reference poses at t -> (B, 171) raw encoder inputs."""
    states = np.atleast_2d(states)
    ref_q = np.atleast_2d(ref_q)
    origin, rot = heading_frame(states)
    cs = canonical_state(states, origin, rot)
    rq = ref_q[:, :Q_DIM].copy()
    rq[:, 0:3] = np.einsum("bij,bj->bi", rot, rq[:, 0:3] - origin)
    rq[:, 3:6] = _root_rot(rot, rq[:, 3:6])
    return np.concatenate([cs, rq], axis=1)
