"""Kinematic motions from other monocular estimators, read as SMPL :class:`~mocon.motion.Motion`.

* **WHAM** (Shin et al. 2024) ``wham_output.pkl``: a ``joblib`` pickle of ``{subject_id: {"pose" (T, 72),
  "trans" (T, 3), "pose_world" (T, 72), "trans_world" (T, 3), "betas" (T, 10), "verts", "frame_ids"}}``.
  The world-frame fields are used (camera-frame ones when the world ones are absent).
* **GVHMR** (Shen et al. 2024) ``hmr4d_results.pt``: a torch file ``{"smpl_params_global": {"global_orient"
  (T, 3), "body_pose" (T, 63), "betas" (T, 10), "transl" (T, 3)}, "smpl_params_incam": ..., "K_fullimg"}``.

Both worlds are gravity-aligned with +Y up; they are carried into our Z-up world by
``W = R_x(+90 deg)`` (:data:`mocon.formats.retarget.Y_UP_TO_Z_UP`): the root orientation becomes
``W R_0`` and, since the root rotates about the pelvis ``J_0``, the pelvis position
``W (J_0 + trans)`` gives ``trans' = W (J_0 + trans) - J_0``. ``J_0`` is the rest pelvis of the body
the motion is later posed with (SMPL's mean ``(0.0012, -0.2233, 0.0286)`` m by default). Neither file
stores a frame rate: it is an argument (the video's fps). Betas are averaged over frames (one shape per
sequence, as in the fit); SMPL's 23 body joints are kept, so the motion's body model is ``smpl``.
"""

from __future__ import annotations

import os
import pickle
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from mocon.body.skeleton import NUM_JOINTS
from mocon.errors import MoconError
from mocon.formats.retarget import Y_UP_TO_Z_UP
from mocon.motion import Motion

SMPL_REST_PELVIS = np.array([0.0012, -0.2233, 0.0286])


def y_up_smpl_to_motion(
    poses: np.ndarray,
    trans: np.ndarray,
    betas: np.ndarray,
    fps: float,
    source: str,
    rest_pelvis: np.ndarray = SMPL_REST_PELVIS,
) -> Motion:
    """SMPL poses (T, 72) and trans (T, 3) in a +Y-up world -> a Z-up Motion."""
    poses = np.asarray(poses, dtype=np.float64).reshape(len(poses), NUM_JOINTS, 3).copy()
    trans = np.asarray(trans, dtype=np.float64)
    world = Rotation.from_matrix(Y_UP_TO_Z_UP)
    poses[:, 0] = (world * Rotation.from_rotvec(poses[:, 0])).as_rotvec()
    trans = (trans + rest_pelvis) @ Y_UP_TO_Z_UP.T - rest_pelvis
    shape = np.asarray(betas, dtype=np.float64)
    shape = shape.mean(axis=0) if shape.ndim == 2 else shape.reshape(-1)
    return Motion(poses=poses, trans=trans, shape=shape, fps=fps, body_model="smpl", source=source)


def _field(d: dict[str, Any], key: str, path: Path, width: int, frames: int | None = None) -> np.ndarray:
    if key not in d:
        raise MoconError(f"{path}: missing field '{key}'")
    value = d[key]
    arr = np.asarray(value.detach().cpu().numpy() if hasattr(value, "detach") else value, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != width or (frames is not None and arr.shape[0] != frames):
        want = f"({frames if frames is not None else 'T'}, {width})"
        raise MoconError(f"{path}: field '{key}' must be {want}, got {arr.shape}")
    return arr


def read_wham(path: str | os.PathLike[str], fps: float = 30.0, subject: int | None = None) -> Motion:
    """The world-frame motion of one subject (the first, or ``subject``) of a ``wham_output.pkl``."""
    import joblib

    p = Path(path)
    try:
        data = joblib.load(p)
    except FileNotFoundError:
        raise MoconError(f"{p}: no such file") from None
    except (pickle.UnpicklingError, EOFError, ValueError, KeyError, OSError) as exc:
        raise MoconError(f"{p}: not a readable WHAM pickle ({exc})") from None
    if not isinstance(data, dict) or not data:
        raise MoconError(f"{p}: expected a dict of subjects, got {type(data).__name__}")
    key = subject if subject is not None else sorted(data)[0]
    if key not in data:
        raise MoconError(f"{p}: no subject {key}; subjects are {sorted(data)}")
    res = data[key]
    world = "pose_world" in res
    pose = _field(res, "pose_world" if world else "pose", p, 72)
    trans = _field(res, "trans_world" if world else "trans", p, 3, len(pose))
    betas = np.asarray(res.get("betas", np.zeros(10)), dtype=np.float64)
    return y_up_smpl_to_motion(pose, trans, betas, fps, source=str(p))


def read_gvhmr(path: str | os.PathLike[str], fps: float = 30.0) -> Motion:
    """The global (gravity-aligned) motion of a GVHMR ``hmr4d_results.pt``."""
    import torch

    p = Path(path)
    if not p.is_file():
        raise MoconError(f"{p}: no such file")
    try:
        data = torch.load(p, map_location="cpu", weights_only=True)
    except (RuntimeError, pickle.UnpicklingError, EOFError, ValueError) as exc:
        raise MoconError(f"{p}: not a readable GVHMR result file ({exc})") from None
    if not isinstance(data, dict) or "smpl_params_global" not in data:
        raise MoconError(f"{p}: missing field 'smpl_params_global'")
    g = data["smpl_params_global"]
    orient = _field(g, "global_orient", p, 3)
    t = len(orient)
    body = _field(g, "body_pose", p, 63, t)
    transl = _field(g, "transl", p, 3, t)
    betas = _field(g, "betas", p, 10, t)
    poses = np.concatenate([orient, body, np.zeros((t, 6))], axis=1)  # SMPL hands: identity
    return y_up_smpl_to_motion(poses, transl, betas, fps, source=str(p))


def is_wham(path: str | os.PathLike[str]) -> bool:
    return Path(path).suffix == ".pkl"


def is_gvhmr(path: str | os.PathLike[str]) -> bool:
    return Path(path).suffix == ".pt"
