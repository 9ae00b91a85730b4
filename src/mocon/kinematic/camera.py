"""A pinhole camera: intrinsics, world->camera extrinsics, projection, JSON files, virtual cameras.

Conventions (OpenCV's): the camera looks along its +Z axis, +X is right and +Y is down in the image;
pixel ``(u, v)`` has its origin at the top-left corner of the image. A world point ``X`` (metres, the
Z-up world) maps to

    x_c = R X + t,        (u, v) = (K[0,0] x_c/z_c + K[0,1] y_c/z_c + K[0,2],  K[1,1] y_c/z_c + K[1,2])

``R`` (3x3) and ``t`` (3,) are the world->camera rotation and translation, ``K`` the 3x3 intrinsics.

A camera JSON file holds ``width``, ``height``, ``R`` (3x3 nested list), ``t`` (3 numbers) and the
intrinsics in one of three ways: ``K`` (3x3); ``fx``, ``fy``, ``cx``, ``cy`` (pixels, i.e.
``K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``); or neither, and then they follow from the image size:
principal point at the image centre and focal length ``f = fov_focal(width, height, fov_deg)``;
``fov_deg`` (optional field) is the *diagonal* field of view and defaults to
:data:`DEFAULT_DIAGONAL_FOV_DEG` (~53.13 degrees, i.e. ``f = sqrt(width^2 + height^2)``, the usual guess
for an uncalibrated phone or webcam video). Any other field, ``K`` together with ``fx``.. that disagree
with it, or ``fov_deg`` beside given intrinsics is an error naming the field. Files with lens distortion
and other calibration formats (OpenCV, Anipose / Pose2Sim) are read by
:func:`mocon.kinematic.camera_files.load_camera`.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mocon.errors import MoconError, refuse_unknown_fields
from mocon.fileio import atomic_path

# Diagonal field of view for which the focal length equals the image diagonal: 2 atan(1/2).
DEFAULT_DIAGONAL_FOV_DEG = math.degrees(2.0 * math.atan(0.5))
# Points closer to the image plane than this (metres, camera depth) are clamped when projecting.
MIN_DEPTH = 1e-3
# The fields of a camera JSON (see the module docstring); PINHOLE_FIELDS spell out K.
PINHOLE_FIELDS: tuple[str, ...] = ("fx", "fy", "cx", "cy")
JSON_FIELDS: tuple[str, ...] = ("width", "height", "R", "t", "K", *PINHOLE_FIELDS, "fov_deg")


def fov_focal(width: int, height: int, fov_deg: float = DEFAULT_DIAGONAL_FOV_DEG) -> float:
    """Focal length in pixels for a diagonal field of view ``fov_deg`` on a ``width`` x ``height`` image."""
    diag = math.hypot(width, height)
    return 0.5 * diag / math.tan(0.5 * math.radians(fov_deg))


def intrinsics_from_size(width: int, height: int, fov_deg: float = DEFAULT_DIAGONAL_FOV_DEG) -> np.ndarray:
    """3x3 intrinsics: square pixels, no skew, principal point at the image centre."""
    f = fov_focal(width, height, fov_deg)
    return np.array([[f, 0.0, width / 2.0], [0.0, f, height / 2.0], [0.0, 0.0, 1.0]])


@dataclass
class Camera:
    """Pinhole camera. ``K`` intrinsics (3, 3); ``R`` (3, 3), ``t`` (3,) world->camera; image size."""

    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    width: int
    height: int

    def __post_init__(self) -> None:
        self.K = np.asarray(self.K, dtype=np.float64)
        self.R = np.asarray(self.R, dtype=np.float64)
        self.t = np.asarray(self.t, dtype=np.float64).reshape(-1)
        self.width = int(self.width)
        self.height = int(self.height)
        self.validate()

    def validate(self, source: str = "camera") -> None:
        for name, arr, shape in (("K", self.K, (3, 3)), ("R", self.R, (3, 3)), ("t", self.t, (3,))):
            if arr.shape != shape:
                raise MoconError(f"{source}: field '{name}' must be {shape}, got {arr.shape}")
            if not np.isfinite(arr).all():
                raise MoconError(f"{source}: field '{name}' is not finite")
        if self.width <= 0 or self.height <= 0:
            size = f"{self.width}x{self.height}"
            raise MoconError(f"{source}: fields 'width', 'height' must be positive, got {size}")
        if self.K[0, 0] <= 0 or self.K[1, 1] <= 0:
            raise MoconError(f"{source}: field 'K' must have positive focal lengths")
        if self.K[1, 0] != 0 or not np.array_equal(self.K[2], (0.0, 0.0, 1.0)):
            raise MoconError(f"{source}: field 'K' must be upper triangular with last row (0, 0, 1)")
        if not np.allclose(self.R @ self.R.T, np.eye(3), atol=1e-4) or np.linalg.det(self.R) < 0:
            raise MoconError(f"{source}: field 'R' is not a rotation matrix")

    # ----------------------------------------------------------------------------------------- geometry
    def ground_axis(self) -> np.ndarray:
        """(3,) the optical axis in the world, projected on the ground plane (z = 0) and normalised: the
        horizontal direction in which a monocular view does not see depth. A camera looking straight
        down has none and gives its image's up direction instead."""
        axis = self.R[2].copy()  # camera z (viewing direction) in world coordinates
        if np.hypot(axis[0], axis[1]) < 1e-6:
            axis = -self.R[1].copy()
        axis[2] = 0.0
        return axis / np.linalg.norm(axis)

    @property
    def focal(self) -> float:
        """Mean focal length in pixels."""
        return float(0.5 * (self.K[0, 0] + self.K[1, 1]))

    @property
    def center(self) -> np.ndarray:
        """Camera centre in world coordinates, ``-R^T t``."""
        return -self.R.T @ self.t

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) world points -> (..., 3) camera coordinates."""
        return np.asarray(points, dtype=np.float64) @ self.R.T + self.t

    def project(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) world points -> (..., 2) pixels (numpy). Depths below :data:`MIN_DEPTH` are clamped."""
        xc = self.to_camera(points)
        z = np.maximum(xc[..., 2:3], MIN_DEPTH)
        uv1 = np.concatenate([xc[..., :2] / z, np.ones_like(z)], axis=-1) @ self.K.T
        return uv1[..., :2]

    def project_torch(self, points: torch.Tensor) -> torch.Tensor:
        """(..., 3) world points -> (..., 2) pixels, differentiable in torch (dtype/device of ``points``)."""
        R = torch.as_tensor(self.R, dtype=points.dtype, device=points.device)
        t = torch.as_tensor(self.t, dtype=points.dtype, device=points.device)
        K = torch.as_tensor(self.K, dtype=points.dtype, device=points.device)
        xc = points @ R.T + t
        z = xc[..., 2:3].clamp_min(MIN_DEPTH)
        xy = xc[..., :2] / z
        u = K[0, 0] * xy[..., 0] + K[0, 1] * xy[..., 1] + K[0, 2]
        v = K[1, 1] * xy[..., 1] + K[1, 2]
        return torch.stack([u, v], dim=-1)

    def depth(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) world points -> (...,) depth along the optical axis."""
        return self.to_camera(points)[..., 2]

    def pixels_per_metre(self, points: np.ndarray) -> np.ndarray:
        """(...,) the image scale ``s = sqrt(f_x f_y) / z`` (px/m) at (..., 3) world points of depth ``z``
        (clamped at :data:`MIN_DEPTH`): how many pixels a metre at those points spans."""
        focal = float(np.sqrt(self.K[0, 0] * self.K[1, 1]))
        return focal / np.maximum(self.depth(points), MIN_DEPTH)

    def back_project(self, pixels: np.ndarray, depth: np.ndarray | float) -> np.ndarray:
        """(..., 2) pixels at camera depth ``depth`` -> (..., 3) world points."""
        uv = np.asarray(pixels, dtype=np.float64)
        uv1 = np.concatenate([uv, np.ones(uv.shape[:-1] + (1,))], axis=-1)
        rays = uv1 @ np.linalg.inv(self.K).T  # z = 1
        xc = rays * np.asarray(depth, dtype=np.float64)[..., None]
        return (xc - self.t) @ self.R  # R^T (xc - t)

    # ---------------------------------------------------------------------------------- constructors
    @classmethod
    def from_size(
        cls,
        width: int,
        height: int,
        R: np.ndarray | None = None,
        t: np.ndarray | None = None,
        fov_deg: float = DEFAULT_DIAGONAL_FOV_DEG,
    ) -> Camera:
        """Camera with intrinsics from the image size (see module docstring); identity pose by default."""
        return cls(
            K=intrinsics_from_size(width, height, fov_deg),
            R=np.eye(3) if R is None else R,
            t=np.zeros(3) if t is None else t,
            width=width,
            height=height,
        )

    @classmethod
    def look_at(
        cls,
        eye: np.ndarray,
        target: np.ndarray,
        width: int = 1280,
        height: int = 720,
        up: np.ndarray = (0.0, 0.0, 1.0),
        fov_deg: float = DEFAULT_DIAGONAL_FOV_DEG,
    ) -> Camera:
        """A virtual camera at ``eye`` looking at ``target``, world ``up`` (Z) pointing up in the image."""
        eye = np.asarray(eye, dtype=np.float64)
        fwd = np.asarray(target, dtype=np.float64) - eye
        if np.linalg.norm(fwd) < 1e-9:
            raise MoconError("look_at: eye and target coincide")
        fwd /= np.linalg.norm(fwd)
        right = np.cross(fwd, np.asarray(up, dtype=np.float64))
        if np.linalg.norm(right) < 1e-9:
            raise MoconError("look_at: viewing direction is parallel to 'up'")
        right /= np.linalg.norm(right)
        down = np.cross(fwd, right)
        R = np.stack([right, down, fwd])
        return cls.from_size(width, height, R=R, t=-R @ eye, fov_deg=fov_deg)

    @classmethod
    def default_for_image(cls, width: int, height: int, height_m: float = 1.0) -> Camera:
        """The camera assumed when none is given: level, ``height_m`` above the ground, looking along +Y."""
        return cls.look_at((0.0, 0.0, height_m), (0.0, 1.0, height_m), width, height)

    # ------------------------------------------------------------------------------------------- files
    def to_dict(self) -> dict[str, Any]:
        return {
            "width": self.width,
            "height": self.height,
            "K": self.K.tolist(),
            "R": self.R.tolist(),
            "t": self.t.tolist(),
        }

    @classmethod
    def from_dict(cls, data: Any, source: str = "camera") -> Camera:
        """A camera from the fields of a camera JSON (module docstring); ``source`` names it in errors."""
        if not isinstance(data, dict):
            raise MoconError(f"{source}: a camera must be a JSON object, got {type(data).__name__}")
        refuse_unknown_fields(source, data, JSON_FIELDS)
        missing = [k for k in ("width", "height", "R", "t") if k not in data]
        pinhole = [k for k in PINHOLE_FIELDS if k in data]
        if pinhole:
            missing += [k for k in PINHOLE_FIELDS if k not in data]
        if missing:
            raise MoconError(f"{source}: missing field(s) {', '.join(repr(k) for k in missing)}")
        if "fov_deg" in data and ("K" in data or pinhole):
            given = "K" if "K" in data else "fx"
            raise MoconError(f"{source}: field 'fov_deg' contradicts field {given!r}: give intrinsics once")
        try:
            width, height = int(data["width"]), int(data["height"])
            R = np.asarray(data["R"], dtype=np.float64)
            t = np.asarray(data["t"], dtype=np.float64)
            if pinhole:
                fx, fy, cx, cy = (float(data[k]) for k in PINHOLE_FIELDS)
                K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
                if "K" in data and not np.allclose(np.asarray(data["K"], dtype=np.float64), K, rtol=1e-6):
                    raise MoconError(f"{source}: fields 'K' and 'fx', 'fy', 'cx', 'cy' disagree")
            elif "K" in data:
                K = np.asarray(data["K"], dtype=np.float64)
            else:
                fov = float(data.get("fov_deg", DEFAULT_DIAGONAL_FOV_DEG))
                if not 0.0 < fov < 180.0:
                    raise MoconError(f"{source}: field 'fov_deg' must be in (0, 180), got {fov}")
                K = intrinsics_from_size(width, height, fov)
        except MoconError:
            raise
        except (TypeError, ValueError) as exc:
            raise MoconError(f"{source}: malformed camera field ({exc})") from None
        if R.shape != (3, 3) or t.reshape(-1).shape != (3,) or K.shape != (3, 3):
            bad = "R" if R.shape != (3, 3) else ("t" if t.reshape(-1).shape != (3,) else "K")
            raise MoconError(f"{source}: field '{bad}' has the wrong shape")
        cam = cls.__new__(cls)
        cam.K, cam.R, cam.t, cam.width, cam.height = K, R, t.reshape(-1), width, height
        cam.validate(source)
        return cam

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Camera:
        p = Path(path)
        if not p.is_file():
            raise MoconError(f"{p}: no such file")
        try:
            data = json.loads(p.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise MoconError(f"{p}: not a readable JSON file ({exc})") from None
        return cls.from_dict(data, source=str(p))

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the camera as JSON (atomically)."""
        with atomic_path(path) as tmp:
            tmp.write_text(json.dumps(self.to_dict(), indent=2) + "\n")
