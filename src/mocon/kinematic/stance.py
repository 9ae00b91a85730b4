"""Planted feet seen in the image: which foot stands still in which frame, from 2D keypoints alone.

A static camera sees a planted foot's ankle keypoint stand still, whatever the person's depth, while a
swinging foot sweeps across the image at about twice the body's speed. Per foot ``f`` and frame ``t``

    v_tf = || p_{t+w,f} - p_{t-w,f} || / (2 w / fps) / l_t

is the ankle keypoint's image speed over a window of ``w`` frames either side (``plant_window`` / 2 s:
one frame's detector jitter averages out), in torso lengths per second (``l_t`` the shoulder-to-hip
midpoint distance in pixels, median over ~1 s, so that a near and a far person read alike; ~0.5 m on an
adult). The foot is planted where ``v_tf < plant_speed`` with the ankle and the torso confidently seen,
in runs of at least ``plant_min_duration`` s. The fit (:mod:`mocon.kinematic.fit`, its ``plant`` term)
holds such a foot still on the surface: the ray through a still keypoint meets the ground in one point,
so a planted foot fixes the body's monocular depth where nothing else does.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import median_filter

from mocon.body.skeleton import COCO17_NAMES

# COCO-17: left / right ankle; shoulders and hips (torso length).
ANKLE_KEYPOINTS = tuple(COCO17_NAMES.index(n) for n in ("left_ankle", "right_ankle"))
SHOULDERS = tuple(COCO17_NAMES.index(n) for n in ("left_shoulder", "right_shoulder"))
HIPS = tuple(COCO17_NAMES.index(n) for n in ("left_hip", "right_hip"))


def fill_nearest(values: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Replace invalid rows by the value of the nearest valid frame (the earlier one on a tie)."""
    idx = np.flatnonzero(valid)
    t = np.arange(len(values))
    nearest = idx[np.clip(np.searchsorted(idx, t), 0, len(idx) - 1)]
    prev = idx[np.clip(np.searchsorted(idx, t) - 1, 0, len(idx) - 1)]
    choose = np.where(np.abs(prev - t) <= np.abs(nearest - t), prev, nearest)
    return values[choose]


def torso_lengths(kp: np.ndarray, min_confidence: float, window: int) -> np.ndarray:
    """(T,) shoulder-midpoint to hip-midpoint distance (px), median-filtered over ``window`` frames;
    frames without confident shoulders and hips take their nearest seen neighbour's (NaN if none)."""
    seen = (kp[:, SHOULDERS + HIPS, 2] >= min_confidence).all(axis=1)
    mid = lambda idx: kp[:, idx, :2].mean(axis=1)  # noqa: E731
    length = np.linalg.norm(mid(SHOULDERS) - mid(HIPS), axis=1)
    if not seen.any():
        return np.full(len(kp), np.nan)
    return median_filter(fill_nearest(length, seen), size=max(1, window), mode="nearest")


def planted_feet(
    keypoints: np.ndarray,
    fps: float,
    max_speed: float,
    window: float,
    min_duration: float,
    min_confidence: float,
) -> np.ndarray:
    """(T, 2) bool: left / right foot planted in frame t (see the module docstring).

    ``keypoints``: (T, 17, 3) COCO-17 pixels and confidences; ``max_speed`` in torso lengths per second;
    ``window`` and ``min_duration`` in seconds.
    """
    kp = np.asarray(keypoints, dtype=np.float64)
    n = len(kp)
    planted = np.zeros((n, 2), dtype=bool)
    w = max(1, int(round(window * fps / 2)))
    if n <= 2 * w:
        return planted
    torso = torso_lengths(kp, min_confidence, int(round(fps)) | 1)
    for f, k in enumerate(ANKLE_KEYPOINTS):
        p, seen = kp[:, k, :2], kp[:, k, 2] >= min_confidence
        speed = np.full(n, np.inf)
        ok = seen[2 * w :] & seen[: -2 * w]
        step = np.linalg.norm(p[2 * w :] - p[: -2 * w], axis=1) * fps / (2 * w)
        speed[w:-w] = np.where(ok, step / np.maximum(torso[w:-w], 1e-6), np.inf)
        planted[:, f] = (speed < max_speed) & seen & np.isfinite(torso)
        planted[:, f] = _drop_short_runs(planted[:, f], max(1, int(round(min_duration * fps))))
    return planted


def _drop_short_runs(mask: np.ndarray, min_len: int) -> np.ndarray:
    """``mask`` with its runs of True shorter than ``min_len`` set False."""
    out = mask.copy()
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        if stop - start < min_len:
            out[start:stop] = False
    return out
