"""Analytic two-bone leg IK on the SMPL tree: put each ankle on a target, keep each foot's orientation.

Pure numpy, vectorised over frames. For one leg (hip ``h``, knee ``k``, ankle ``a``; SMPL joints
1/4/7 left, 2/5/8 right) of a motion posed on a rest skeleton ``r`` (24, 3):

* Bones in their parent's frame: thigh ``u1 = r_k - r_h`` (in the hip joint's frame), shin
  ``u2 = r_a - r_k`` (in the knee's frame). Forward kinematics gives the world rotations ``G_j`` and the
  hip's world position ``H``; the ankle target is ``P`` and ``d = |P - H|``.
* **Knee** (law of cosines, general form). The knee turns about a hinge axis ``n`` fixed in the thigh
  frame (SMPL's knee flexion axis: +X, shin swinging back; a retarget may pass its exact axis). With
  the original knee rotation ``K0`` the new one is ``K = Rot(n, phi) K0`` and, writing ``w = K0 u2`` and
  ``x_par``/``x_perp`` for components along / across ``n``,

      |u1 + Rot(n, phi) w|^2 = l1^2 + l2^2 + 2 (c + rho cos(phi - phi0)),
      c = u1_par . w_par,  rho cos phi0 = u1_perp . w_perp,  rho sin phi0 = u1_perp . (n x w_perp).

  ``phi = phi0`` is the most extended leg (straight when the bones can align); flexion from there is
  ``beta = arccos(clip(((d^2 - l1^2 - l2^2) / 2 - c) / rho, -1, 1))`` in ``[0, pi]`` and
  ``phi = phi0 + beta``: the knee only ever bends forward of straight (the hinge's positive range).
  A target out of reach clips to the straight leg (``beta = 0``) aimed at it; one nearer than the
  folded leg reaches clips to the fold (``beta = pi``). For bones perpendicular to ``n`` this is the
  textbook ``d^2 = l1^2 + l2^2 + 2 l1 l2 cos(beta)``.
* **Hip** (swing). With the new knee, the hip-to-ankle vector is ``v = G_h (u1 + K u2)``; the hip's world
  rotation becomes ``G_h' = M G_h`` with ``M`` the rotation of least angle taking ``v`` onto ``P - H``.
  The least rotation adds no twist about the leg, so the knee's plane stays as close as it can to the
  original; its local rotation is ``G_parent^T G_h'``.
* **Ankle**: ``G_a`` is kept, so its local rotation becomes ``(G_h' K)^T G_a``: the foot (and the
  SMPL foot joint rigid below it) keeps its world orientation exactly.

The ankle then lies at ``P`` to float precision whenever ``P`` is reachable.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from mocon.body.skeleton import NUM_JOINTS, PARENTS

LEGS: dict[str, tuple[int, int, int]] = {"left": (1, 4, 7), "right": (2, 5, 8)}
KNEE_AXIS = np.array([1.0, 0.0, 0.0])  # SMPL knee flexion: about +X of the thigh frame, shin swings back


def forward_kinematics_np(
    poses: np.ndarray, trans: np.ndarray, rest: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(T, 24, 3) world joint positions and (T, 24, 3, 3) world rotations of SMPL axis-angles."""
    t = poses.shape[0]
    local = Rotation.from_rotvec(poses.reshape(-1, 3)).as_matrix().reshape(t, NUM_JOINTS, 3, 3)
    rot = np.empty_like(local)
    pos = np.empty((t, NUM_JOINTS, 3))
    for j, p in enumerate(PARENTS):
        if p < 0:
            rot[:, j] = local[:, j]
            pos[:, j] = rest[j] + trans
        else:
            rot[:, j] = rot[:, p] @ local[:, j]
            pos[:, j] = pos[:, p] + rot[:, p] @ (rest[j] - rest[p])
    return pos, rot


def _rodrigues(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations about unit ``axis`` (T, 3) by ``angle`` (T,)."""
    k = np.zeros((*axis.shape[:-1], 3, 3))
    k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -axis[..., 2], axis[..., 1], -axis[..., 0]
    k = k - np.swapaxes(k, -1, -2)
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def min_rotations(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations of least angle taking directions ``a`` (T, 3) onto ``b`` (T, 3).

    Identity where either is (near) zero; half a turn about an axis orthogonal to ``a`` when opposite.
    """
    na, nb = np.linalg.norm(a, axis=-1), np.linalg.norm(b, axis=-1)
    ok = (na > 1e-12) & (nb > 1e-12)
    a = np.where(ok[:, None], a / np.where(ok, na, 1.0)[:, None], [1.0, 0.0, 0.0])
    b = np.where(ok[:, None], b / np.where(ok, nb, 1.0)[:, None], [1.0, 0.0, 0.0])
    axis = np.cross(a, b)
    s = np.linalg.norm(axis, axis=-1)
    c = np.einsum("ti,ti->t", a, b)
    opposite = (s < 1e-12) & (c < 0)
    alt = np.cross(a, np.where((np.abs(a[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]))
    axis = np.where(opposite[:, None], alt, axis)
    norm = np.linalg.norm(axis, axis=-1)
    unit = axis / np.where(norm > 1e-15, norm, 1.0)[:, None]
    angle = np.where(opposite, np.pi, np.arctan2(s, c))
    return _rodrigues(unit, np.where(norm > 1e-15, angle, 0.0))


def solve_leg_ik(
    poses: np.ndarray,
    trans: np.ndarray,
    rest: np.ndarray,
    ankle_targets: dict[str, np.ndarray],
    knee_axis: dict[str, np.ndarray] | np.ndarray | None = None,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Hip, knee and ankle rotations that put the ankles on ``ankle_targets`` (module docstring).

    Args:
        poses: (T, 24, 3) SMPL axis-angles; trans (T, 3); rest (24, 3) the skeleton they are posed on.
        ankle_targets: ``{"left": (T, 3), "right": (T, 3)}`` world ankle positions (either may be left out).
        knee_axis: hinge axis ``n`` in the thigh (hip joint) frame, one (3,) for both legs or per leg;
            default :data:`KNEE_AXIS`.
    Returns:
        new poses (T, 24, 3) (only hips, knees and ankles change) and, per solved leg, the knee flexion
        ``beta`` (T,) in [0, pi] measured from the most extended leg.
    """
    poses = np.array(poses, dtype=np.float64)
    trans = np.asarray(trans, dtype=np.float64)
    rest = np.asarray(rest, dtype=np.float64)
    t = poses.shape[0]
    pos, rot = forward_kinematics_np(poses, trans, rest)
    flexion: dict[str, np.ndarray] = {}
    for side, target in ankle_targets.items():
        h, k, a = LEGS[side]
        axis = KNEE_AXIS if knee_axis is None else (
            knee_axis[side] if isinstance(knee_axis, dict) else knee_axis
        )  # fmt: skip
        n = np.broadcast_to(np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis), (t, 3))
        target = np.broadcast_to(np.asarray(target, dtype=np.float64), (t, 3))
        u1, u2 = rest[k] - rest[h], rest[a] - rest[k]
        l1, l2 = np.linalg.norm(u1), np.linalg.norm(u2)
        g_parent, g_hip, g_ankle = rot[:, PARENTS[h]], rot[:, h], rot[:, a]
        k0 = np.swapaxes(g_hip, 1, 2) @ rot[:, k]  # original knee local rotation
        w = k0 @ u2
        u1n = np.einsum("ti,i->t", n, u1)[:, None] * n
        wn = np.einsum("ti,ti->t", n, w)[:, None] * n
        u1p, wp = u1 - u1n, w - wn
        c = np.einsum("ti,ti->t", u1n, wn)
        x = np.einsum("ti,ti->t", u1p, wp)
        y = np.einsum("ti,ti->t", u1p, np.cross(n, wp))
        rho, phi0 = np.hypot(x, y), np.arctan2(y, x)
        d = np.linalg.norm(target - pos[:, h], axis=-1)
        cos_b = ((d**2 - l1**2 - l2**2) / 2.0 - c) / np.maximum(rho, 1e-12)
        beta = np.arccos(np.clip(cos_b, -1.0, 1.0))
        knee = _rodrigues(n, phi0 + beta) @ k0
        leg = np.einsum("tij,tj->ti", g_hip, u1 + knee @ u2)  # hip -> ankle, new knee, before the swing
        g_hip_new = min_rotations(leg, target - pos[:, h]) @ g_hip
        g_knee_new = g_hip_new @ knee
        local = {
            h: np.swapaxes(g_parent, 1, 2) @ g_hip_new,
            k: knee,
            a: np.swapaxes(g_knee_new, 1, 2) @ g_ankle,
        }
        for j, m in local.items():
            poses[:, j] = Rotation.from_matrix(m).as_rotvec()
        flexion[side] = beta
    return poses, flexion
