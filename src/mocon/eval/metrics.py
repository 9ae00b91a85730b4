"""The paper's metrics (Neural MoCon section 4.1) and the usual plausibility measures.

All positions are in metres, shaped (T, J, 3) in the Z-up world; errors are returned in millimetres.

* MPJPE: mean over frames and joints of ``||x_pred - x_gt||`` after subtracting each frame's root joint.
* PA-MPJPE: MPJPE after a per-frame similarity Procrustes alignment (scale s, rotation R, translation t
  minimising ``sum_j ||s R x_pred_j + t - x_gt_j||^2``, Umeyama 1991).
* e_S, sigma_S (PhysCap, Shimada et al. 2020): with per-frame joint displacements
  ``v_t = x_{t+1} - x_t``, ``e_t,j = | ||v^gt_t,j|| - ||v^pred_t,j|| |``; e_S is its mean, sigma_S its
  standard deviation (mm per frame).
* e_fz: mean absolute error of the foot joints' height, ``|z_pred - z_gt|``.
* Acceleration error: mean ``||a_pred - a_gt||`` of second differences ``a_t = x_{t+1} - 2x_t + x_{t-1}``
  (mm per frame^2).
* Foot skating: share of foot-contact frame pairs (a foot within ``foot_contact_height`` of its standing
  height in two consecutive frames, :func:`foot_contacts`) in which it moves horizontally faster than
  ``foot_slide_speed``.
* Ground penetration: mean over frames of how far the lowest given point is below the ground.
* Success rate: share of trials that tracked the whole motion without a fall.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from mocon import config
from mocon.body.skeleton import FEET

MM = 1000.0
GroundHeight = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _check_pair(pred: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pred, gt = np.asarray(pred, dtype=np.float64), np.asarray(gt, dtype=np.float64)
    if pred.shape != gt.shape or pred.ndim != 3 or pred.shape[-1] != 3:
        raise ValueError(f"prediction {pred.shape} and ground truth {gt.shape} must both be (T, J, 3)")
    return pred, gt


def mpjpe(pred: np.ndarray, gt: np.ndarray, root: int | None = 0) -> float:
    """Mean per-joint position error in mm, root-relative (``root=None``: absolute positions)."""
    pred, gt = _check_pair(pred, gt)
    if root is not None:
        pred = pred - pred[:, root : root + 1]
        gt = gt - gt[:, root : root + 1]
    return float(np.linalg.norm(pred - gt, axis=-1).mean() * MM)


def procrustes_align(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per-frame similarity transform of ``pred`` (T, J, 3) onto ``gt`` (Umeyama's closed form)."""
    pred, gt = _check_pair(pred, gt)
    mu_p, mu_g = pred.mean(axis=1, keepdims=True), gt.mean(axis=1, keepdims=True)
    p, g = pred - mu_p, gt - mu_g
    cov = np.einsum("tji,tjk->tik", g, p)  # (T, 3, 3) = sum_j g_j p_j^T
    u, sig, vt = np.linalg.svd(cov)
    d = np.sign(np.linalg.det(u @ vt))
    fix = np.ones_like(sig)
    fix[:, -1] = d
    rot = u @ (fix[:, :, None] * vt)
    var_p = (p**2).sum(axis=(1, 2))
    scale = (sig * fix).sum(axis=1) / np.where(var_p > 0, var_p, 1.0)
    return scale[:, None, None] * np.einsum("tik,tjk->tji", rot, p) + mu_g


def pa_mpjpe(pred: np.ndarray, gt: np.ndarray) -> float:
    """MPJPE in mm after per-frame similarity Procrustes alignment."""
    aligned = procrustes_align(pred, gt)
    return float(np.linalg.norm(aligned - np.asarray(gt), axis=-1).mean() * MM)


def smoothness_error(pred: np.ndarray, gt: np.ndarray) -> tuple[float, float]:
    """(e_S, sigma_S) in mm per frame: PhysCap's difference of joint velocity magnitudes."""
    pred, gt = _check_pair(pred, gt)
    if pred.shape[0] < 2:
        raise ValueError("e_S needs at least two frames")
    speed_p = np.linalg.norm(np.diff(pred, axis=0), axis=-1)
    speed_g = np.linalg.norm(np.diff(gt, axis=0), axis=-1)
    err = np.abs(speed_g - speed_p) * MM
    return float(err.mean()), float(err.std())


def foot_height_error(pred: np.ndarray, gt: np.ndarray, feet: Sequence[int] = FEET) -> float:
    """e_fz in mm: mean absolute height error of the foot joints."""
    pred, gt = _check_pair(pred, gt)
    idx = list(feet)
    return float(np.abs(pred[:, idx, 2] - gt[:, idx, 2]).mean() * MM)


def acceleration_error(pred: np.ndarray, gt: np.ndarray) -> float:
    """Mean norm of the difference of second differences, mm per frame^2."""
    pred, gt = _check_pair(pred, gt)
    if pred.shape[0] < 3:
        raise ValueError("acceleration error needs at least three frames")
    acc_p = pred[2:] - 2 * pred[1:-1] + pred[:-2]
    acc_g = gt[2:] - 2 * gt[1:-1] + gt[:-2]
    return float(np.linalg.norm(acc_p - acc_g, axis=-1).mean() * MM)


def flat_ground(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The ground plane z = 0 as a height function ``(x, y) -> z``."""
    return np.zeros_like(x)


def foot_heights(
    joints: np.ndarray, feet: Sequence[int] = FEET, ground: GroundHeight = flat_ground
) -> np.ndarray:
    """(T, F) height of the foot joints above the ground."""
    foot = np.asarray(joints, dtype=np.float64)[:, list(feet)]
    return foot[..., 2] - ground(foot[..., 0], foot[..., 1])


def standing_heights(height: np.ndarray) -> np.ndarray:
    """(F,) each foot's standing height from its (T, F) heights above the ground: the lowest over the
    sequence, clipped to ``[0, foot_sole_offset_max]`` (``config/eval.yaml``)."""
    lowest = height.min(axis=0) if height.size else np.zeros(height.shape[1])
    return np.clip(lowest, 0.0, config.load("eval")["foot_sole_offset_max"])


def foot_contacts(
    joints: np.ndarray,
    feet: Sequence[int] = FEET,
    ground: GroundHeight = flat_ground,
    contact_height: float | None = None,
    sole_offset: float | np.ndarray | None = None,
) -> np.ndarray:
    """(T, F) bool: foot ``f`` is on the ground at frame ``t`` when ``h_tf - o_f < contact_height``.

    ``h_tf`` is the foot joint's height above the ground and ``o_f`` the height of that joint above the
    sole when the foot stands on the ground: the SMPL foot joint (ball of the foot) sits several
    centimetres above the sole (4-5.5 cm on the FreeBody character), so a threshold on the raw joint
    height either never or always fires. ``sole_offset`` gives ``o_f`` (m, a scalar or one per foot);
    None takes each foot's lowest height over the sequence, clipped to ``[0, foot_sole_offset_max]``
    (a foot that goes below the ground counts from the ground; one that never comes lower than the
    cap is never down), i.e. the sequence's own standing height of that foot.
    """
    h = config.load("eval")["foot_contact_height"] if contact_height is None else contact_height
    height = foot_heights(joints, feet, ground)
    if sole_offset is None:
        offset = standing_heights(height)
    else:
        offset = np.broadcast_to(np.asarray(sole_offset, dtype=np.float64), height.shape[1:])
    return (height - offset) < h


def foot_skating(
    joints: np.ndarray,
    fps: float,
    feet: Sequence[int] = FEET,
    ground: GroundHeight = flat_ground,
    contact_height: float | None = None,
    slide_speed: float | None = None,
    sole_offset: float | np.ndarray | None = None,
) -> float:
    """Share of foot-contact frame pairs (:func:`foot_contacts` at both frames) in which the foot
    moves horizontally faster than ``slide_speed`` (m/s). Returns 0.0 when no foot is ever in contact.
    """
    v = config.load("eval")["foot_slide_speed"] if slide_speed is None else slide_speed
    foot = np.asarray(joints, dtype=np.float64)[:, list(feet)]  # (T, F, 3)
    down = foot_contacts(joints, feet, ground, contact_height, sole_offset)
    contact = down[1:] & down[:-1]
    speed = np.linalg.norm(np.diff(foot[..., :2], axis=0), axis=-1) * fps
    n = int(contact.sum())
    return float((contact & (speed > v)).sum() / n) if n else 0.0


def ground_penetration(points: np.ndarray, ground: GroundHeight = flat_ground) -> float:
    """Mean over frames of the depth (mm) of the lowest point below the ground (0 when above).

    ``points`` is (T, P, 3): joints, or the lowest points of the character's geometry.
    """
    pts = np.asarray(points, dtype=np.float64)
    below = ground(pts[..., 0], pts[..., 1]) - pts[..., 2]
    return float(np.clip(below.max(axis=1), 0.0, None).mean() * MM)


def success_rate(successes: Sequence[bool]) -> float:
    """Share of successful trials."""
    if len(successes) == 0:
        raise ValueError("success rate of no trials")
    return float(np.mean(np.asarray(successes, dtype=bool)))
