"""The ``Motion`` record: what every stage reads and writes.

A motion is per-frame axis-angle rotations of the 24 SMPL joints (joint 0 the global orientation in
the Z-up world), root translation, one body-shape vector, a frame rate and the id of the body model
the shape belongs to. It is stored as an AMASS-style npz (``poses`` (T, 72), ``trans``, ``betas``,
``mocap_framerate``, ``gender``) plus ``body_model`` and, optionally, ``contacts``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from mocon.body.skeleton import NUM_JOINTS
from mocon.errors import MoconError
from mocon.fileio import atomic_path, read_npz

GENDERS = ("neutral", "male", "female")


def _check_sigma(sigma: float) -> None:
    """A smoothing width must be a finite number of seconds >= 0."""
    if not (np.isfinite(sigma) and sigma >= 0):
        raise MoconError(f"smoothing sigma must be a number of seconds >= 0, got {sigma}")


def low_pass(x: np.ndarray, frames: float) -> np.ndarray:
    """``x`` (T, ...) filtered along time by a Gaussian of ``frames`` standard deviation (zero phase).

    Each end is padded with the least-squares line through its first (last) ``P + 1`` samples, ``P`` the
    filter's reach: a linear trend passes unchanged up to the ends, where padding with the end values
    bends it, and an end sample's own noise is still averaged away (which point reflection about it
    would keep)."""
    from scipy.ndimage import gaussian_filter1d

    n = len(x)
    pad = int(4.0 * frames + 0.5)  # gaussian_filter1d's reach (truncate 4)
    flat = x.reshape(n, -1)
    w = min(n, max(pad + 1, 2))
    t = np.arange(w, dtype=np.float64)
    head = np.polyfit(t, flat[:w], 1)  # (2, D): slope, intercept
    tail = np.polyfit(t, flat[n - w :], 1)
    before = np.arange(-pad, 0, dtype=np.float64)[:, None] * head[0] + head[1]
    after = (w - 1 + np.arange(1, pad + 1, dtype=np.float64))[:, None] * tail[0] + tail[1]
    padded = np.concatenate([before, flat, after])
    return gaussian_filter1d(padded, frames, axis=0, mode="nearest")[pad : pad + n].reshape(x.shape)


@dataclass
class Motion:
    poses: np.ndarray  # (T, 24, 3) axis-angle
    trans: np.ndarray  # (T, 3) metres, Z up
    shape: np.ndarray  # (B,) body-model shape coefficients
    fps: float
    body_model: str = "free"
    gender: str = "neutral"
    contacts: np.ndarray | None = None  # (T, 2) bool: left foot, right foot on the ground
    source: str = field(default="<memory>", compare=False)  # file or clip it came from, for messages

    def __post_init__(self) -> None:
        self.poses = np.asarray(self.poses, dtype=np.float64)
        self.trans = np.asarray(self.trans, dtype=np.float64)
        self.shape = np.asarray(self.shape, dtype=np.float64).reshape(-1)
        if self.contacts is not None:
            self.contacts = np.asarray(self.contacts, dtype=bool)
        self.validate()

    @property
    def num_frames(self) -> int:
        return int(self.poses.shape[0])

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame."""
        return (self.num_frames - 1) / self.fps if self.num_frames else 0.0

    def validate(self) -> None:
        """Raise :class:`MoconError` naming the field and, for bad values, the first bad frame."""
        src = self.source
        if self.poses.ndim != 3 or self.poses.shape[1:] != (NUM_JOINTS, 3):
            raise MoconError(f"{src}: field 'poses' must be (T, {NUM_JOINTS}, 3), got {self.poses.shape}")
        t = self.num_frames
        if t < 1:
            raise MoconError(f"{src}: field 'poses' has no frames")
        if self.trans.shape != (t, 3):
            raise MoconError(f"{src}: field 'trans' must be ({t}, 3) to match poses, got {self.trans.shape}")
        for name, arr in (("poses", self.poses), ("trans", self.trans)):
            bad = ~np.isfinite(arr.reshape(t, -1)).all(axis=1)
            if bad.any():
                raise MoconError(f"{src}: field '{name}' is not finite at frame {int(np.argmax(bad))}")
        if not np.isfinite(self.shape).all():
            raise MoconError(f"{src}: field 'betas' is not finite")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise MoconError(f"{src}: field 'mocap_framerate' must be a positive number, got {self.fps}")
        if self.gender not in GENDERS:
            raise MoconError(f"{src}: field 'gender' must be one of {GENDERS}, got {self.gender!r}")
        if self.contacts is not None and self.contacts.shape != (t, 2):
            raise MoconError(f"{src}: field 'contacts' must be ({t}, 2), got {self.contacts.shape}")

    def slice(self, start: int, stop: int | None = None) -> Motion:
        c = None if self.contacts is None else self.contacts[start:stop]
        return replace(self, poses=self.poses[start:stop], trans=self.trans[start:stop], contacts=c)

    def resample(self, fps: float) -> Motion:
        """The same motion at another frame rate over the same time span.

        Rotations are interpolated by spherical linear interpolation (slerp) per joint, translation
        linearly, contacts by nearest frame.
        """
        if fps <= 0:
            raise MoconError(f"target fps must be positive, got {fps}")
        t_src = np.arange(self.num_frames) / self.fps
        n_out = int(np.floor(self.duration * fps + 1e-9)) + 1
        t_out = np.arange(n_out) / fps
        if self.num_frames == 1:
            return replace(self, fps=float(fps))
        poses = np.empty((n_out, NUM_JOINTS, 3))
        for j in range(NUM_JOINTS):
            slerp = Slerp(t_src, Rotation.from_rotvec(self.poses[:, j]))
            poses[:, j] = slerp(t_out).as_rotvec()
        trans = np.stack([np.interp(t_out, t_src, self.trans[:, k]) for k in range(3)], axis=1)
        contacts = None
        if self.contacts is not None:
            nearest = np.clip(np.rint(t_out * self.fps).astype(int), 0, self.num_frames - 1)
            contacts = self.contacts[nearest]
        return replace(self, poses=poses, trans=trans, fps=float(fps), contacts=contacts)

    def smoothed(self, sigma: float) -> Motion:
        """The motion low-pass filtered in time by a Gaussian of ``sigma`` seconds (zero phase).

        Translation is filtered per axis; each joint's rotation as its unit quaternion (signs made
        continuous, filtered per component, renormalised), which for the small angles within a window is
        the rotation mean. The ends are padded by the line through the end frames (:func:`low_pass`), so
        that a motion keeps its speed up to its first and last frame: padded with the end frames, make
        demo's fitted walk (sigma one frame) started 16 mm ahead at 28% less speed, and the character
        that tracked it started too slow and fell behind. ``sigma = 0`` returns ``self``.
        """
        _check_sigma(sigma)
        if sigma == 0 or self.num_frames < 3:
            return self
        s = sigma * self.fps  # frames
        trans = low_pass(self.trans, s)
        q = Rotation.from_rotvec(self.poses.reshape(-1, 3)).as_quat().reshape(self.num_frames, NUM_JOINTS, 4)
        flip = np.cumprod(np.where(np.sum(q[1:] * q[:-1], axis=-1) < 0, -1.0, 1.0), axis=0)
        q[1:] *= flip[..., None]
        q = low_pass(q, s)
        q /= np.linalg.norm(q, axis=-1, keepdims=True)
        poses = Rotation.from_quat(q.reshape(-1, 4)).as_rotvec().reshape(self.poses.shape)
        return replace(self, poses=poses, trans=trans)

    def smoothed_along(self, direction: np.ndarray, sigma: float) -> Motion:
        """The motion with the root translation's component along the unit ``direction`` (3,) low-pass
        filtered by a Gaussian of ``sigma`` seconds (zero phase), the rest unchanged:
        ``x' = x + ((G_sigma * (x . d)) - x . d) d``. The filter acts on what is left after the
        least-squares line through ``x . d`` over time (added back after), so that a steady motion along
        ``d`` (a walk towards the camera) keeps its path and speed up to the ends, where padding by the
        end frames would bend it. ``sigma = 0`` returns ``self``."""
        _check_sigma(sigma)
        d = np.asarray(direction, dtype=np.float64)
        if d.shape != (3,) or not np.isclose(np.linalg.norm(d), 1.0):
            raise MoconError(f"smoothing direction must be a unit 3-vector, got {direction}")
        if sigma == 0 or self.num_frames < 3:
            return self
        from scipy.ndimage import gaussian_filter1d

        along = self.trans @ d
        t = np.arange(self.num_frames, dtype=np.float64)
        trend = np.polyval(np.polyfit(t, along, 1), t)
        low = trend + gaussian_filter1d(along - trend, sigma * self.fps, mode="reflect")
        return replace(self, trans=self.trans + (low - along)[:, None] * d[None])

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write an AMASS-style npz (atomically: a failed write leaves no file)."""
        arrays: dict[str, np.ndarray] = {
            "poses": self.poses.reshape(self.num_frames, -1),
            "trans": self.trans,
            "betas": self.shape,
            "mocap_framerate": np.array(self.fps),
            "gender": np.array(self.gender),
            "body_model": np.array(self.body_model),
        }
        if self.contacts is not None:
            arrays["contacts"] = self.contacts
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Motion:
        """Read our npz or an AMASS npz (``poses`` (T, 72) or (T, 156) SMPL-H; extra joints dropped)."""
        p = Path(path)
        data = read_npz(p)
        for key in ("poses", "trans"):
            if key not in data:
                raise MoconError(f"{p}: missing field '{key}'")
        poses = np.asarray(data["poses"], dtype=np.float64)
        if poses.ndim != 2 or poses.shape[1] % 3 or poses.shape[1] < 3 * NUM_JOINTS:
            raise MoconError(f"{p}: field 'poses' must be (T, 72) or wider axis-angles, got {poses.shape}")
        if poses.shape[1] > 3 * NUM_JOINTS:
            # SMPL-H / SMPL-X layouts: the first 22 body joints are SMPL's; SMPL's hand joints 22, 23
            # have no counterpart, so they are set to the identity.
            body = poses[:, : 22 * 3]
            poses = np.concatenate([body, np.zeros((poses.shape[0], 6))], axis=1)
        fps_key = "mocap_framerate" if "mocap_framerate" in data else "mocap_frame_rate"
        if fps_key not in data:
            raise MoconError(f"{p}: missing field 'mocap_framerate'")
        gender = str(data.get("gender", np.array("neutral")))
        gender = gender.removeprefix("b'").removesuffix("'")
        return cls(
            poses=poses.reshape(poses.shape[0], NUM_JOINTS, 3),
            trans=data["trans"],
            shape=data.get("betas", np.zeros(10)),
            fps=float(data[fps_key]),
            body_model=str(data.get("body_model", np.array("smpl"))),
            gender=gender,
            contacts=data.get("contacts"),
            source=str(p),
        )
