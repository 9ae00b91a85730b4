"""SMPL-tree poses fitted to 3D joint positions, for captures that record positions only.

Targets ``p_tj`` (metres, the Z-up world) are given for some of the 24 SMPL joints (NaN elsewhere) with
weights ``w_j`` (``config/position_fit.yaml``). The variables are, per frame, the 24 axis-angles
``theta_t`` (joint 0 the global orientation) and the translation ``tau_t``, and one body shape ``beta``:

    L = sum_t sum_j w_j ||FK_j(theta_t, tau_t, beta) - p_tj||^2 + lambda_pose sum_t ||theta_t,1..23||^2
      + lambda_smooth sum_t ||theta_{t+1} - 2 theta_t + theta_{t-1}||_1..23^2 + lambda_shape ||beta||^2

minimised by L-BFGS (strong Wolfe line search) from the zero (T-) pose, upright: the root rotation
takes SMPL's canonical frame (+X to the person's left, +Y up, +Z forward) to the world's with +X along
the horizontal hip line (right hip to left hip) and +Y along world +Z; ``tau`` puts the pelvis on its
target. The root is not smoothed (its axis-angle may wrap); the positions pin it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from mocon import config as mconfig
from mocon.body.model import BodyModel
from mocon.body.skeleton import JOINT_INDEX, NUM_JOINTS
from mocon.errors import MoconError, refuse_unknown_fields
from mocon.motion import Motion

FIELDS = ("weights", "pose_prior", "smooth", "shape_prior", "iterations", "history_size")


@dataclass
class PositionFitConfig:
    """Weights and iterations of the position fit; :meth:`default` reads ``config/position_fit.yaml``."""

    weights: dict[str, float]
    pose_prior: float
    smooth: float
    shape_prior: float
    iterations: int
    history_size: int

    @classmethod
    def default(cls) -> PositionFitConfig:
        data = mconfig.load("position_fit")
        refuse_unknown_fields("config position_fit", data, FIELDS)
        refuse_unknown_fields("config position_fit: weights", data["weights"], JOINT_INDEX)
        return cls(**{k: data[k] for k in FIELDS})

    def joint_weights(self) -> np.ndarray:
        """(24,) weight of each SMPL joint (0 for joints the config does not list)."""
        w = np.zeros(NUM_JOINTS)
        for name, value in self.weights.items():
            w[JOINT_INDEX[name]] = float(value)
        return w


@dataclass
class PositionFit:
    motion: Motion
    joint_error: np.ndarray  # (T,) mean distance (metres) of the weighted joints that have targets


def upright_root(targets: np.ndarray) -> np.ndarray:
    """(T, 3) root axis-angles of an upright body whose hip line is the targets' (see module docstring)."""
    left = targets[:, JOINT_INDEX["left_hip"]] - targets[:, JOINT_INDEX["right_hip"]]
    left[:, 2] = 0.0
    norm = np.linalg.norm(left, axis=-1, keepdims=True)
    if not np.isfinite(norm).all() or (norm < 1e-6).any():
        raise MoconError("position fit: the hip targets are missing or coincide in some frame")
    left /= norm
    up = np.broadcast_to(np.array([0.0, 0.0, 1.0]), left.shape)
    forward = np.cross(left, up)
    return Rotation.from_matrix(np.stack([left, up, forward], axis=-1)).as_rotvec()


def fit_positions(
    targets: np.ndarray,
    body: BodyModel,
    fps: float,
    config: PositionFitConfig | None = None,
    source: str = "positions",
) -> PositionFit:
    """Fit FreeBody-style poses to (T, 24, 3) joint targets (NaN: not given); see the module docstring."""
    cfg = config or PositionFitConfig.default()
    p = np.asarray(targets, dtype=np.float64)
    if p.ndim != 3 or p.shape[1:] != (NUM_JOINTS, 3) or len(p) == 0:
        raise MoconError(f"{source}: position targets must be (T, {NUM_JOINTS}, 3), got {p.shape}")
    given = np.isfinite(p).all(axis=-1)
    w = cfg.joint_weights()[None] * given  # (T, 24)
    if not (w > 0).any(axis=1).all():
        frame = int(np.argmin((w > 0).any(axis=1)))
        raise MoconError(f"{source}: frame {frame} has no weighted joint target")
    dt = torch.float64
    target = torch.as_tensor(np.where(given[..., None], p, 0.0), dtype=dt)
    weight = torch.as_tensor(w, dtype=dt)
    shape = body.zero_shape().to(dt).clone().requires_grad_(True)
    poses0 = np.zeros((len(p), NUM_JOINTS, 3))
    poses0[:, 0] = upright_root(p)
    with torch.no_grad():
        rest = body(torch.as_tensor(poses0, dtype=dt), torch.zeros(len(p), 3, dtype=dt), shape).joints
    pelvis = p[:, JOINT_INDEX["pelvis"]]
    trans0 = np.where(np.isfinite(pelvis), pelvis, np.nanmean(p, axis=1)) - rest[:, 0].numpy()
    poses = torch.as_tensor(poses0, dtype=dt).requires_grad_(True)
    trans = torch.as_tensor(trans0, dtype=dt).requires_grad_(True)
    opt = torch.optim.LBFGS([poses, trans, shape], lr=1.0, max_iter=cfg.iterations,
                            history_size=cfg.history_size, line_search_fn="strong_wolfe")  # fmt: skip

    def closure() -> torch.Tensor:
        opt.zero_grad()
        joints = body(poses, trans, shape).joints
        loss = (weight * ((joints - target) ** 2).sum(-1)).sum()
        loss = loss + cfg.pose_prior * (poses[:, 1:] ** 2).sum() + cfg.shape_prior * (shape**2).sum()
        if len(p) >= 3:
            loss = loss + cfg.smooth * ((poses[2:, 1:] - 2 * poses[1:-1, 1:] + poses[:-2, 1:]) ** 2).sum()
        loss.backward()
        return loss

    opt.step(closure)
    with torch.no_grad():
        dist = (body(poses, trans, shape).joints - target).norm(dim=-1).numpy()
    used = w > 0
    error = (dist * used).sum(axis=1) / used.sum(axis=1)
    motion = Motion(poses=poses.detach().numpy(), trans=trans.detach().numpy(),
                    shape=shape.detach().numpy(), fps=fps, body_model=getattr(body, "model_id", "free"),
                    source=source)  # fmt: skip
    return PositionFit(motion, error)


def smpl_targets(points: np.ndarray, names: Sequence[str | None]) -> np.ndarray:
    """(T, 24, 3) targets from (T, K, 3) points of a skeleton whose K joints are ``names`` (SMPL names
    or None); SMPL joints no point maps to are NaN, and two points on one SMPL joint are an error."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 3 or pts.shape[1] != len(names) or pts.shape[2] != 3:
        raise MoconError(f"positions: expected (T, {len(names)}, 3) points, got {pts.shape}")
    out = np.full((len(pts), NUM_JOINTS, 3), np.nan)
    seen: set[str] = set()
    for k, name in enumerate(names):
        if name is None:
            continue
        if name in seen:
            raise MoconError(f"positions: two joints map to SMPL joint {name!r}")
        seen.add(name)
        out[:, JOINT_INDEX[name]] = pts[:, k]
    return out
