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

**Supporting feet** (``control.yaml`` ``support_feet``). A retargeted or fitted reference often holds a
foot a few centimetres above the floor while it stands on it (the kick's back foot hovers 25-33 mm in its
wind-up: the DeepMimic foot boxes are not FreeBody's), so the character stands on one leg where the
person stood on two and cannot push off the other: on the kick the root drifted 145 mm from the
reference in 10 frames. After grounding, each foot ``f`` at frame ``t`` whose lowest point ``l_{t,f}``
is near the ground and whose ankle moves slowly (horizontal speed ``v_{t,f}``) is moved vertically by

    dz_{t,f} = -l_{t,f} * ramp(|l_{t,f}|; h0, h1) * ramp(v_{t,f}; v0, v1),
    ramp(x; a, b) = clip((b - x) / (b - a), 0, 1)

(fully below ``h0`` / ``v0``, not at all above ``h1`` / ``v1``), smoothed over time by a Gaussian of
``sigma`` frames (never below the ground: ``dz >= -l``), and the leg is re-posed by analytic two-bone IK
(:func:`mocon.formats.leg_ik.solve_leg_ik`: hip and knee turn, the foot keeps its world orientation).
A swing foot passing low but fast is left alone; a foot already on the ground has ``l = 0``.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from scipy.ndimage import gaussian_filter1d

from mocon.errors import MoconError
from mocon.formats.leg_ik import LEGS, forward_kinematics_np, solve_leg_ik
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


def planted_feet(
    lows: np.ndarray, feet: np.ndarray, fps: float, max_height: float, max_speed: float
) -> np.ndarray:
    """(T, 2) True where a foot of the (grounded) reference is planted: its lowest point ``lows``
    (T, 2) within ``max_height`` of the ground and its joints ``feet`` (T, 2, J, 3) (ankle, toes)
    moving horizontally slower than ``max_speed`` (central differences)."""
    feet = np.asarray(feet, dtype=np.float64)
    if feet.shape[0] < 2:
        return np.asarray(lows) < max_height
    vel = np.gradient(feet[..., :2], 1.0 / fps, axis=0)  # (T, 2, J, 2)
    speed = np.linalg.norm(vel, axis=-1).max(axis=-1)
    return (np.asarray(lows) < max_height) & (speed < max_speed)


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


def _ramp(x: np.ndarray, full: float, none: float) -> np.ndarray:
    """1 at or below ``full``, 0 at or above ``none``, linear between."""
    return np.clip((none - x) / max(none - full, 1e-12), 0.0, 1.0)


def support_offsets(
    lows: np.ndarray,
    ankles: np.ndarray,
    fps: float,
    heights: tuple[float, float],
    speeds: tuple[float, float],
    sigma: float = 1.0,
) -> np.ndarray:
    """(T, 2) vertical ankle offsets (m) that put slow, near-ground feet on the ground (module text)
    from the grounded reference's foot lowest points ``lows`` (T, 2) and ankle positions ``ankles``
    (T, 2, 3)."""
    lows = np.asarray(lows, dtype=np.float64)
    ankles = np.asarray(ankles, dtype=np.float64)
    if lows.shape[0] < 2:
        speed = np.zeros_like(lows)
    else:
        speed = np.linalg.norm(np.gradient(ankles[..., :2], 1.0 / fps, axis=0), axis=-1)
    dz = -lows * _ramp(np.abs(lows), *heights) * _ramp(speed, *speeds)
    if sigma > 0:
        dz = gaussian_filter1d(dz, sigma, axis=0, mode="nearest")
    return np.maximum(dz, -lows)  # the smoothing pushes no foot below the ground


def move_ankles(motion: Motion, rest: np.ndarray, offsets: np.ndarray) -> Motion:
    """``motion`` with each leg re-posed by IK so its ankle moves by ``offsets`` (T, 2, 3) (left,
    right; world metres); ``rest`` (24, 3) is the skeleton it is posed on."""
    pos, _ = forward_kinematics_np(motion.poses, motion.trans, rest)
    targets = {side: pos[:, LEGS[side][2]] + offsets[:, i] for i, side in enumerate(("left", "right"))}
    poses, _ = solve_leg_ik(motion.poses, motion.trans, rest, targets)
    return replace(motion, poses=poses)
