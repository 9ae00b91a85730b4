"""Synthetic 2D observations of a known motion, for tests, experiments and ``mocon demo``.

A :class:`~mocon.motion.Motion` is posed with a body model, its COCO-17 keypoints are projected
through a (virtual) camera, Gaussian pixel noise is added and a random share of keypoints is dropped
(confidence 0, pixel set to 0 as detectors report a miss). Kept keypoints get confidences drawn
uniformly from ``conf_range``; keypoints behind the camera or outside the image are dropped too.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from dataclasses import replace as dc_replace

import numpy as np
import torch

from mocon.body.model import BodyModel
from mocon.errors import MoconError
from mocon.kinematic.camera import DEFAULT_DIAGONAL_FOV_DEG, Camera
from mocon.motion import Motion

HeightFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass
class Observation:
    """Keypoints (T, 17, 3) x, y, confidence seen by ``camera``, with the ground truth behind them."""

    keypoints: np.ndarray
    fps: float
    camera: Camera
    joints: np.ndarray  # (T, 24, 3) ground-truth joints
    keypoints3d: np.ndarray  # (T, 17, 3) ground-truth COCO-17 keypoints
    source: str = "synthetic"

    @property
    def num_frames(self) -> int:
        return int(self.keypoints.shape[0])

    def track(self):  # -> mocon.formats.keypoints.KeypointTrack
        """The observation as a :class:`mocon.formats.keypoints.KeypointTrack`."""
        from mocon.formats.keypoints import KeypointTrack

        return KeypointTrack(
            keypoints=self.keypoints,
            fps=self.fps,
            width=self.camera.width,
            height=self.camera.height,
            source=self.source,
        )


def pose(motion: Motion, body: BodyModel):
    """Body-model output (joints, keypoints, rotations) of a motion, float64."""
    with torch.no_grad():
        return body(
            torch.as_tensor(motion.poses, dtype=torch.float64),
            torch.as_tensor(motion.trans, dtype=torch.float64),
            torch.as_tensor(motion.shape, dtype=torch.float64),
        )


def place_on_ground(
    motion: Motion, body: BodyModel, height: float | HeightFn = 0.0, offset: tuple[float, float] = (0, 0)
) -> Motion:
    """Shift ``motion`` (by ``offset`` in x, y, then vertically) so its lowest sole point over the clip
    touches the ground ``height`` (a number or a function ``(x, y) -> z``) under it."""
    from mocon.kinematic.fit import FitConfig, foot_points  # local: fit imports this module's peers

    trans = motion.trans.copy()
    trans[:, :2] += np.asarray(offset, dtype=np.float64)
    moved = dc_replace(motion, trans=trans)
    out = pose(moved, body)
    feet = foot_points(body, out, torch.as_tensor(motion.shape), FitConfig.default()).numpy()
    ground = height(feet[..., 0], feet[..., 1]) if callable(height) else np.full(feet.shape[:2], height)
    trans[:, 2] -= float((feet[..., 2] - ground).min())
    return dc_replace(motion, trans=trans)


def _orbit_eye(
    joints: np.ndarray, distance: float, azimuth_deg: float, height: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mean pelvis, camera position ``distance`` metres from it horizontally in the direction
    ``azimuth_deg`` at ``height``, that horizontal unit direction) of (T, 24, 3) ``joints``."""
    centre = np.asarray(joints, dtype=np.float64)[:, 0].mean(axis=0)
    a = np.radians(azimuth_deg)
    direction = np.array([np.cos(a), np.sin(a), 0.0])
    eye = centre + distance * direction
    eye[2] = height
    return centre, eye, direction


def orbit_camera(
    joints: np.ndarray,
    distance: float = 4.5,
    azimuth_deg: float = -90.0,
    height: float = 1.2,
    width: int = 1280,
    height_px: int = 720,
) -> Camera:
    """A virtual camera ``distance`` metres from the motion's mean pelvis (horizontally), at ``height``,
    looking at it; ``azimuth_deg`` is the camera's direction from the centre (-90: on the -Y side)."""
    centre, eye, _ = _orbit_eye(joints, distance, azimuth_deg, height)
    target = centre.copy()
    target[2] = 0.5 * (centre[2] + height)
    return Camera.look_at(eye, target, width=width, height=height_px)


def pitched_camera(
    joints: np.ndarray,
    distance: float = 4.5,
    azimuth_deg: float = -90.0,
    height: float = 1.2,
    pitch_deg: float = 0.0,
    focal: float | None = None,
    width: int = 1280,
    height_px: int = 720,
) -> Camera:
    """A virtual camera ``distance`` metres from the motion's mean pelvis (horizontally, in the direction
    ``azimuth_deg`` as in :func:`orbit_camera`), at ``height``, heading towards it and pitched down by
    ``pitch_deg``; ``focal`` in pixels (default: the image-size guess of :mod:`mocon.kinematic.camera`)."""
    _, eye, direction = _orbit_eye(joints, distance, azimuth_deg, height)
    p = np.radians(pitch_deg)
    target = eye - np.cos(p) * direction - np.array([0.0, 0.0, np.sin(p)])
    half_diag = 0.5 * np.hypot(width, height_px)
    fov = DEFAULT_DIAGONAL_FOV_DEG if focal is None else 2.0 * np.degrees(np.arctan(half_diag / focal))
    return Camera.look_at(eye, target, width=width, height=height_px, fov_deg=float(fov))


def observe(
    motion: Motion,
    body: BodyModel,
    camera: Camera | None = None,
    noise_px: float = 2.0,
    dropout: float = 0.05,
    conf_range: tuple[float, float] = (0.6, 1.0),
    seed: int = 0,
) -> Observation:
    """Noisy COCO-17 keypoints of ``motion`` through ``camera`` (default :func:`orbit_camera`)."""
    if noise_px < 0 or not 0.0 <= dropout < 1.0:
        raise MoconError(f"noise_px must be >= 0 and dropout in [0, 1), got {noise_px}, {dropout}")
    out = pose(motion, body)
    joints, kp3 = out.joints.numpy(), out.keypoints.numpy()
    cam = camera or orbit_camera(joints)
    rng = np.random.default_rng(seed)
    pix = cam.project(kp3) + rng.normal(0.0, noise_px, size=kp3.shape[:2] + (2,))
    conf = rng.uniform(conf_range[0], conf_range[1], size=kp3.shape[:2])
    drop = rng.random(kp3.shape[:2]) < dropout
    depth = cam.depth(kp3)
    off = (pix[..., 0] < 0) | (pix[..., 0] >= cam.width) | (pix[..., 1] < 0) | (pix[..., 1] >= cam.height)
    drop |= off | (depth <= 0.05)
    conf[drop] = 0.0
    pix[drop] = 0.0
    kp = np.concatenate([pix, conf[..., None]], axis=-1)
    return Observation(kp, motion.fps, cam, joints, kp3, source=f"synthetic:{motion.source}")
