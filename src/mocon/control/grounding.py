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
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mocon.errors import MoconError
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
