"""The ``Sequence`` record every benchmark loader yields, and the helpers the loaders share.

A sequence is one monocular test clip: ground-truth 3D joints in metres in the Z-up world (gravity
along -Z), in the dataset's own joint order, plus the correspondences to the joints our metrics compare
on (the SMPL 24-joint tree of :mod:`mocon.body.skeleton` and COCO-17), and what a capture run needs as
input: 2D keypoints, the camera, the scene mesh.

Comparing a prediction with the ground truth::

    pred, gt = seq.pair_smpl(pred_joints24)      # both (T, M, 3), the pelvis first when it is mapped
    mpjpe(pred, gt)
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence as Seq
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from mocon.body.skeleton import COCO17_NAMES, JOINT_NAMES, NUM_JOINTS, NUM_KEYPOINTS
from mocon.errors import MoconError
from mocon.kinematic.camera import Camera
from mocon.motion import Motion

MM = 1000.0


@dataclass
class Sequence:
    """One benchmark clip.

    ``to_smpl[j]`` / ``to_coco[j]`` give the SMPL-24 joint / COCO-17 keypoint that dataset joint ``j``
    corresponds to, or -1 where it has none. ``keypoints`` are COCO-17 pixels with a confidence (0 where
    the dataset has no such keypoint). ``scene_to_world`` (4x4) maps the scene mesh file's coordinates
    into this sequence's world (units and axes), when a mesh is given.
    """

    name: str
    fps: float
    joints: np.ndarray  # (T, J, 3) metres, Z-up world
    joint_names: tuple[str, ...]
    to_smpl: tuple[int, ...]
    to_coco: tuple[int, ...]
    dataset: str = ""
    keypoints: np.ndarray | None = None  # (T, 17, 3) COCO-17 u, v (pixels), confidence
    camera: Camera | None = None
    scene_mesh: Path | None = None
    scene_to_world: np.ndarray | None = None  # (4, 4)
    motion: Motion | None = None  # ground-truth body-model motion (SMPL-based sets)
    source: str = field(default="<memory>", compare=False)

    def __post_init__(self) -> None:
        self.joints = np.asarray(self.joints, dtype=np.float64)
        self.joint_names = tuple(self.joint_names)
        self.to_smpl = tuple(int(i) for i in self.to_smpl)
        self.to_coco = tuple(int(i) for i in self.to_coco)
        if self.keypoints is not None:
            self.keypoints = np.asarray(self.keypoints, dtype=np.float64)
        self.validate()

    @property
    def num_frames(self) -> int:
        return int(self.joints.shape[0])

    def validate(self) -> None:
        src = f"{self.source} ({self.name})"
        j = self.joints
        if j.ndim != 3 or j.shape[-1] != 3 or j.shape[0] < 1:
            raise MoconError(f"{src}: ground-truth joints must be (T, J, 3) with T >= 1, got {j.shape}")
        n = j.shape[1]
        for what, seq in (
            ("joint_names", self.joint_names),
            ("to_smpl", self.to_smpl),
            ("to_coco", self.to_coco),
        ):
            if len(seq) != n:
                raise MoconError(f"{src}: '{what}' has {len(seq)} entries for {n} joints")
        for what, seq, hi in (
            ("to_smpl", self.to_smpl, NUM_JOINTS),
            ("to_coco", self.to_coco, NUM_KEYPOINTS),
        ):
            used = [i for i in seq if i >= 0]
            if any(i >= hi for i in used) or len(set(used)) != len(used):
                raise MoconError(f"{src}: '{what}' must map to distinct indices below {hi}")
        bad = ~np.isfinite(j.reshape(j.shape[0], -1)).all(axis=1)
        if bad.any():
            raise MoconError(f"{src}: ground-truth joints are not finite at frame {int(np.argmax(bad))}")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise MoconError(f"{src}: fps must be positive, got {self.fps}")
        if self.keypoints is not None and self.keypoints.shape != (j.shape[0], NUM_KEYPOINTS, 3):
            raise MoconError(
                f"{src}: keypoints must be ({j.shape[0]}, {NUM_KEYPOINTS}, 3), got {self.keypoints.shape}"
            )
        if self.motion is not None and self.motion.num_frames != j.shape[0]:
            raise MoconError(f"{src}: motion has {self.motion.num_frames} frames, joints {j.shape[0]}")

    # ---------------------------------------------------------------------------------- comparison
    def smpl_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """(dataset joint indices, SMPL indices) of the mapped joints, sorted by SMPL index."""
        pairs = sorted((s, d) for d, s in enumerate(self.to_smpl) if s >= 0)
        return np.array([d for _, d in pairs], dtype=int), np.array([s for s, _ in pairs], dtype=int)

    def coco_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """(dataset joint indices, COCO-17 indices) of the mapped joints, sorted by COCO index."""
        pairs = sorted((c, d) for d, c in enumerate(self.to_coco) if c >= 0)
        return np.array([d for _, d in pairs], dtype=int), np.array([c for c, _ in pairs], dtype=int)

    def pair_smpl(self, pred: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A prediction (T, 24, 3) on the SMPL tree -> (pred, gt), both (T, M, 3) on the shared joints."""
        pred = np.asarray(pred, dtype=np.float64)
        if pred.shape != (self.num_frames, NUM_JOINTS, 3):
            raise MoconError(f"{self.name}: prediction must be ({self.num_frames}, 24, 3), got {pred.shape}")
        d, s = self.smpl_pairs()
        return pred[:, s], self.joints[:, d]

    def pair_coco(self, pred: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A prediction (T, 17, 3) of COCO-17 keypoints -> (pred, gt) on the shared joints."""
        pred = np.asarray(pred, dtype=np.float64)
        if pred.shape != (self.num_frames, NUM_KEYPOINTS, 3):
            raise MoconError(f"{self.name}: prediction must be ({self.num_frames}, 17, 3), got {pred.shape}")
        d, c = self.coco_pairs()
        return pred[:, c], self.joints[:, d]

    def smpl_joints(self) -> np.ndarray:
        """(T, 24, 3) ground truth on the SMPL tree, NaN where the dataset has no such joint."""
        out = np.full((self.num_frames, NUM_JOINTS, 3), np.nan)
        d, s = self.smpl_pairs()
        out[:, s] = self.joints[:, d]
        return out

    # ---------------------------------------------------------------------------------- resampling
    def resample(self, fps: float) -> Sequence:
        """The same clip at ``fps``: a frame stride when the rates divide, else linear interpolation.

        Keypoints take the nearest source frame; the motion is resampled by :meth:`Motion.resample`.
        """
        if fps <= 0:
            raise MoconError(f"target fps must be positive, got {fps}")
        if abs(fps - self.fps) < 1e-9:
            return self
        ratio = self.fps / fps
        if abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1:
            step = int(round(ratio))
            kp = None if self.keypoints is None else self.keypoints[::step]
            mo = None if self.motion is None else _motion_stride(self.motion, step)
            return replace(self, joints=self.joints[::step], keypoints=kp, motion=mo, fps=float(fps))
        t_src = np.arange(self.num_frames) / self.fps
        n_out = int(np.floor((self.num_frames - 1) / self.fps * fps + 1e-9)) + 1
        t_out = np.arange(n_out) / fps
        flat = self.joints.reshape(self.num_frames, -1)
        joints = np.stack([np.interp(t_out, t_src, flat[:, k]) for k in range(flat.shape[1])], axis=1)
        nearest = np.clip(np.rint(t_out * self.fps).astype(int), 0, self.num_frames - 1)
        kp = None if self.keypoints is None else self.keypoints[nearest]
        mo = None if self.motion is None else self.motion.resample(fps)
        if mo is not None and mo.num_frames != n_out:
            mo = mo.slice(0, n_out)
        return replace(self, joints=joints.reshape(n_out, -1, 3), keypoints=kp, motion=mo, fps=float(fps))


def _motion_stride(motion: Motion, step: int) -> Motion:
    c = None if motion.contacts is None else motion.contacts[::step]
    return replace(
        motion, poses=motion.poses[::step], trans=motion.trans[::step], contacts=c, fps=motion.fps / step
    )


# -------------------------------------------------------------------------------------- joint maps
def index_map(names: Seq[str], pairs: dict[str, str], targets: Seq[str]) -> tuple[int, ...]:
    """For each dataset joint name, the index in ``targets`` of ``pairs[name]`` (or -1)."""
    tidx = {n: i for i, n in enumerate(targets)}
    return tuple(tidx[pairs[n]] if n in pairs else -1 for n in names)


def smpl_map(names: Seq[str], pairs: dict[str, str]) -> tuple[int, ...]:
    return index_map(names, pairs, JOINT_NAMES)


def coco_map(names: Seq[str], pairs: dict[str, str]) -> tuple[int, ...]:
    return index_map(names, pairs, COCO17_NAMES)


def to_coco17(points: np.ndarray, to_coco: Seq[int], conf: np.ndarray | None = None) -> np.ndarray:
    """(T, J, 2) dataset-order pixels (optionally (T, J) confidences) -> (T, 17, 3) COCO-17.

    COCO keypoints the dataset lacks get confidence 0 and position 0.
    """
    points = np.asarray(points, dtype=np.float64)
    t = points.shape[0]
    out = np.zeros((t, NUM_KEYPOINTS, 3))
    for j, c in enumerate(to_coco):
        if c >= 0:
            out[:, c, :2] = points[:, j, :2]
            out[:, c, 2] = 1.0 if conf is None else conf[:, j]
    return out


# ---------------------------------------------------------------------------------------- up axis
_AXES = {"x": 0, "y": 1, "z": 2}


def up_rotation(axis: str) -> np.ndarray:
    """The proper rotation that carries the world direction ``axis`` ("+y", "-z", ...) onto +Z."""
    if len(axis) != 2 or axis[0] not in "+-" or axis[1] not in _AXES:
        raise MoconError(f"up axis must be one of +x, -x, +y, -y, +z, -z, got {axis!r}")
    c = {
        "+z": np.eye(3),
        "-z": np.diag([1.0, -1.0, -1.0]),
        "+y": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),
        "-y": np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),
        "+x": np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]]),
        "-x": np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]),
    }
    return c[axis]


def detect_up(joints: np.ndarray, head: Seq[int], feet: Seq[int]) -> str:
    """The world axis (with sign) along which the head lies above the feet, on average over frames."""
    v = np.nanmean(joints[:, list(head)].mean(axis=1) - joints[:, list(feet)].mean(axis=1), axis=0)
    k = int(np.argmax(np.abs(v)))
    return ("+" if v[k] >= 0 else "-") + "xyz"[k]


def world_to_z_up(
    joints: np.ndarray, up: str, head: Seq[int], feet: Seq[int]
) -> tuple[np.ndarray, np.ndarray, str]:
    """Rotate (T, J, 3) joints so that ``up`` ("auto" or "+y", ...) becomes +Z. Returns (joints, A, up)."""
    if up == "auto":
        up = detect_up(joints, head, feet)
    a = up_rotation(up)
    return joints @ a.T, a, up


def camera_in_new_world(
    K: np.ndarray, R: np.ndarray, t: np.ndarray, a: np.ndarray, scale: float, width: int, height: int
) -> Camera:
    """World->camera ``x_c = R X + t`` given in the old world and units; new world ``X' = scale A X``.

    In the new world ``x_c' = scale x_c = R A^T X' + scale t``.
    """
    return Camera(
        K=K,
        R=np.asarray(R) @ a.T,
        t=scale * np.asarray(t, dtype=np.float64).reshape(3),
        width=width,
        height=height,
    )


def similarity4(a: np.ndarray, scale: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = scale * a
    return m


# --------------------------------------------------------------------------------------- file access
def require_dir(path: Path, what: str) -> Path:
    if not path.is_dir():
        raise MoconError(f"{path}: no such directory (expected {what})")
    return path


def require_file(path: Path, what: str) -> Path:
    if not path.is_file():
        raise MoconError(f"{path}: no such file (expected {what})")
    return path


def load_json(path: Path, what: str) -> Any:
    require_file(path, what)
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MoconError(f"{path}: not a readable JSON file ({exc}); expected {what}") from None


def load_npz_dict(path: Path, key: str, what: str) -> Any:
    """A pickled object stored under ``key`` of an npz (VideoPose3D's dict-of-dicts files)."""
    require_file(path, what)
    try:
        with np.load(path, allow_pickle=True) as npz:
            if key not in npz.files:
                raise MoconError(f"{path}: missing field '{key}' (expected {what})")
            value = npz[key]
    except (OSError, ValueError, EOFError) as exc:
        raise MoconError(f"{path}: not a readable npz file ({exc}); expected {what}") from None
    return value.item() if value.dtype == object and value.shape == () else value


def as_path(root: str | os.PathLike[str]) -> Path:
    return Path(os.fspath(root)).expanduser()
