"""Setting a reference motion on flat ground before it is tracked.

A retargeted or estimated reference rarely has its feet on the floor of the simulated character: the
DeepMimic clips on the FreeBody character sink 17.5 mm (walk) or float, and a kick's stance foot
hovers 3-6 cm above the lowest point the clip ever reaches (its foot boxes differ from the clip's).
A PD-tracked character stands on the ground, so a hovering stance foot is a target it can only meet by
hopping, and the search then drifts and falls. Two ways to shift the reference vertically
(``control.yaml`` ``ground_reference``):

``clip``
    one shift for the whole clip, ``dz = -min_t l_t`` where ``l_t = min_f l_{t,f}`` is the height of
    the lowest point of the lower foot at frame ``t`` (its link box, :meth:`SimDynamics.foot_lows`);
``stance``
    the clip shift first; then at every *support* frame, where the lower foot is planted (within
    ``max_height`` of the ground after the clip shift and moving slower than ``max_speed``), the shift
    that puts it on the ground, ``dz_t = -l_t``; between support frames (flight, a jump, a hovering
    frame) ``dz_t`` is interpolated linearly in time (held constant before the first and after the last
    support frame), so a flight phase keeps its shape, but never lower than ``-l_t`` (no foot goes
    below the ground, e.g. a fast foot at touch-down). The reference root's vertical velocity gets
    ``d(dz)/dt`` (central differences) so the state stays consistent.

Only the root height changes: root-relative metrics (MPJPE, PA-MPJPE) of the reference do not.

Before the shift, :func:`flatten_support_feet` levels planted feet: a foot whose sole (the ankle link
box's bottom face) is tilted by less than ``max_tilt`` while it is planted is rotated about the ankle
so that the sole lies flat, ``R_a' = P^T Delta^w P R_a`` with ``P`` the world rotation of the knee,
``Delta`` the smallest rotation taking the sole normal ``W e_y`` (``W = P R_a``, canonical up ``e_y``)
to the world's up and ``w`` a per-frame weight (1 when planted, ramped over ``blend`` frames). On the
DeepMimic walk retargeted onto FreeBody the stance foot stood 5-15 deg toe-down on one edge of its box
(the four lowest corners spread 47 mm on average): the simulated foot rocked on that edge and slid
(foot skating 0.9-1.0 against the clip's 0.03). A fitted reference is worse off: COCO-17 has no toe
keypoint, so nothing in the fit sets the foot's pitch.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mocon.body.skeleton import ANKLES, PARENTS
from mocon.errors import MoconError
from mocon.motion import Motion
from mocon.sim.state import Q_DIM

MODES = ("none", "clip", "stance")
ROOT_VZ = Q_DIM + 2  # index of the root's vertical velocity in a 114-D state


def stance_shift(
    lows: np.ndarray, feet: np.ndarray, fps: float, max_height: float, max_speed: float
) -> np.ndarray:
    """(T,) vertical shift per frame from the feet's lowest points ``lows`` (T, 2) and the positions of
    the two foot joints ``feet`` (T, 2, 3) (their speed tells a planted foot); see the module text."""
    lows = np.asarray(lows, dtype=np.float64)
    t = lows.shape[0]
    low = lows.min(axis=1)
    clip = -float(low.min())
    if t < 2:
        return np.full(t, clip)
    lower = lows.argmin(axis=1)
    vel = np.gradient(np.asarray(feet, dtype=np.float64), 1.0 / fps, axis=0)  # (T, 2, 3)
    speed = np.linalg.norm(vel[np.arange(t), lower], axis=-1)
    support = (low + clip < max_height) & (speed < max_speed)
    if not support.any():
        return np.full(t, clip)
    frames = np.nonzero(support)[0]
    return np.maximum(np.interp(np.arange(t), frames, -low[frames]), -low)


def planted(lows: np.ndarray, ankles: np.ndarray, fps: float, max_height: float, max_speed: float) -> np.ndarray:
    """(T, 2) per foot: its lowest point within ``max_height`` of the ground after the clip shift (the
    lowest point over the clip on z = 0) and its ankle (``ankles`` (T, 2, 3)) slower than ``max_speed``."""
    lows = np.asarray(lows, dtype=np.float64)
    if lows.shape[0] < 2:
        return np.zeros(lows.shape, dtype=bool)
    speed = np.linalg.norm(np.gradient(np.asarray(ankles, dtype=np.float64), 1.0 / fps, axis=0), axis=-1)
    return (lows - lows.min() < max_height) & (speed < max_speed)


def _chain_rotation(poses: np.ndarray, joint: int) -> Any:
    """World rotations (T,) of SMPL ``joint``'s frame: the product of the local rotations from the root."""
    from scipy.spatial.transform import Rotation

    chain = []
    j = joint
    while j >= 0:
        chain.append(j)
        j = PARENTS[j]
    r = Rotation.identity(poses.shape[0])
    for j in reversed(chain):
        r = r * Rotation.from_rotvec(poses[:, j])
    return r


def flatten_support_feet(
    motion: Motion, support: np.ndarray, max_tilt: float, blend: int = 2
) -> tuple[Motion, np.ndarray]:
    """``motion`` with the soles of planted feet levelled (see the module text) and the (T, 2) tilt
    (rad) each sole had. ``support`` (T, 2) marks the planted frames of the left and right foot."""
    from scipy.spatial.transform import Rotation

    poses = motion.poses.copy()
    t = poses.shape[0]
    tilts = np.zeros((t, 2))
    up = np.array([0.0, 0.0, 1.0])
    for side, ankle in enumerate(ANKLES):
        knee = _chain_rotation(poses, PARENTS[ankle])
        world = knee * Rotation.from_rotvec(poses[:, ankle])
        normal = world.apply(np.array([0.0, 1.0, 0.0]))  # canonical up of the foot box
        cross = np.cross(normal, up)
        angle = np.arctan2(np.linalg.norm(cross, axis=-1), normal @ up)
        tilts[:, side] = angle
        weight = (support[:, side] & (angle < max_tilt)).astype(np.float64)
        if blend > 0 and t > 1:  # ramp in and out: a weight falls off linearly over `blend` frames
            ramp = np.maximum(0.0, 1.0 - np.abs(np.arange(-blend, blend + 1)) / (blend + 1))
            idx = np.clip(np.arange(t)[:, None] + np.arange(-blend, blend + 1)[None], 0, t - 1)
            weight = np.max(weight[idx] * ramp[None], axis=1)
        axis = cross / np.maximum(np.linalg.norm(cross, axis=-1, keepdims=True), 1e-12)
        delta = Rotation.from_rotvec(axis * (weight * angle)[:, None])
        poses[:, ankle] = (knee.inv() * delta * world).as_rotvec()
    out = Motion(poses, motion.trans, motion.shape, motion.fps, motion.body_model, motion.gender,
                 motion.contacts, motion.source)  # fmt: skip
    return out, tilts


def ground_states(
    dyn: Any,
    states: np.ndarray,
    mode: str,
    max_height: float = 0.08,
    max_speed: float = 0.6,
    fps: float = 30.0,
) -> tuple[np.ndarray, np.ndarray]:
    """``states`` (T, 114) shifted vertically by ``mode`` (see the module text), and the (T,) shift.

    ``dyn`` gives the feet: :meth:`foot_lows` (None off flat ground: nothing is shifted) and
    :meth:`features` (foot joint positions). ``mode`` ``none`` returns the states unchanged.
    """
    if mode not in MODES:
        raise MoconError(f"ground_reference must be one of {', '.join(MODES)}, got {mode!r}")
    t = states.shape[0]
    lows = None if mode == "none" else dyn.foot_lows(states)
    if lows is None:
        return states, np.zeros(t)
    if mode == "clip":
        shift = np.full(t, -float(lows.min()))
    else:
        from mocon.body.skeleton import ANKLES

        feet = dyn.features(states).joints[:, list(ANKLES)]
        shift = stance_shift(lows, feet, fps, max_height, max_speed)
    out = np.array(states, dtype=np.float64)
    out[:, 2] += shift
    if t >= 2:
        out[:, ROOT_VZ] += np.gradient(shift, 1.0 / fps)
    return out, shift
