"""The scene as a signed distance field on a voxel grid, and the fit's interaction term (eq. 4).

The SDF ``phi(x)`` of a scene mesh is positive outside the solid, negative inside (penetration) and
zero on its surface. It is computed once on a uniform grid of ``resolution`` points per axis (the
paper's 256^3 by default; supplement, "Details on SDF") over an axis-aligned box, with libigl's
``signed_distance`` (AABB tree, winding-number sign), and sampled at query points by differentiable
trilinear interpolation (``torch.nn.functional.grid_sample`` on the 5-D grid, ``align_corners=True``,
so grid point ``i`` sits exactly at ``lo + i * (hi - lo) / (n - 1)``).

Outside the box, a point ``x`` is clamped to the box, ``c = clamp(x)``, and
``phi(x) ~= phi(c) + sign(phi(c)) ||x - c||``, a continuous extension that keeps the sign.

Interaction term (eq. 4 with the Geman-McClure robustifier, Geman & McClure 1987):

    L_scene = sum_t sum_k rho(phi(x_tk)),     rho(d) = d^2 / (d^2 + sigma^2)

over the foot points ``x_tk`` (see :func:`mocon.kinematic.fit.foot_points`). ``rho`` is about
``(d/sigma)^2`` near the surface and saturates at 1 for feet far from it, so an airborne foot is
barely pulled down while a foot near the ground is drawn onto it and a penetrating one pushed out.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
import trimesh

from mocon.errors import MoconError

DEFAULT_RESOLUTION = 256
_CHUNK = 1 << 21  # query points per libigl call (bounds peak memory)


def geman_mcclure(x: torch.Tensor, sigma: float) -> torch.Tensor:
    """rho(x) = x^2 / (x^2 + sigma^2), elementwise."""
    x2 = x * x
    return x2 / (x2 + sigma * sigma)


@dataclass
class SceneSDF:
    """Signed distances ``values[i, j, k]`` at ``lo + (i, j, k) * spacing`` (metres)."""

    values: np.ndarray  # (Nx, Ny, Nz)
    lo: np.ndarray  # (3,)
    hi: np.ndarray  # (3,)

    def __post_init__(self) -> None:
        self.values = np.asarray(self.values, dtype=np.float64)
        self.lo = np.asarray(self.lo, dtype=np.float64)
        self.hi = np.asarray(self.hi, dtype=np.float64)
        if self.values.ndim != 3 or min(self.values.shape) < 2:
            raise MoconError(f"SDF grid must be 3-D with at least 2 points per axis, got {self.values.shape}")
        if not (self.hi > self.lo).all():
            raise MoconError(f"SDF box must have hi > lo, got lo={self.lo} hi={self.hi}")
        self._cache: dict[tuple[torch.dtype, torch.device], tuple[torch.Tensor, ...]] = {}

    @property
    def resolution(self) -> tuple[int, int, int]:
        return tuple(int(n) for n in self.values.shape)  # type: ignore[return-value]

    @property
    def spacing(self) -> np.ndarray:
        return (self.hi - self.lo) / (np.asarray(self.values.shape) - 1)

    @classmethod
    def from_mesh(
        cls,
        mesh: trimesh.Trimesh,
        bounds: np.ndarray | None = None,
        resolution: int | Sequence[int] = DEFAULT_RESOLUTION,
        padding: float = 0.25,
        max_distance: float | None = None,
    ) -> SceneSDF:
        """Sample the mesh's signed distance on a grid over ``bounds`` ((2, 3) lo/hi; default the
        mesh's bounds padded by ``padding`` metres). ``max_distance`` truncates |phi| (faster)."""
        if len(mesh.faces) == 0:
            raise MoconError("scene mesh has no triangles")
        import igl  # libigl; imported here so that modules importing this one load fast

        if bounds is None:
            bounds = np.asarray(mesh.bounds, dtype=np.float64) + np.array([[-padding], [padding]])
        bounds = np.asarray(bounds, dtype=np.float64)
        res = (resolution,) * 3 if np.isscalar(resolution) else tuple(resolution)
        if len(res) != 3 or min(res) < 2:
            raise MoconError(f"SDF resolution must be >= 2 per axis, got {resolution}")
        axes = [np.linspace(bounds[0, a], bounds[1, a], int(res[a])) for a in range(3)]
        verts = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
        faces = np.ascontiguousarray(mesh.faces, dtype=np.int64)
        ub = np.inf if max_distance is None else float(max_distance)
        lb = -ub
        values = np.empty(tuple(int(n) for n in res))
        nyz = values.shape[1] * values.shape[2]
        gy, gz = np.meshgrid(axes[1], axes[2], indexing="ij")
        slab = max(1, _CHUNK // nyz)
        for i0 in range(0, values.shape[0], slab):
            xs = axes[0][i0 : i0 + slab]
            pts = np.column_stack(
                [np.repeat(xs, nyz), np.tile(gy.ravel(), len(xs)), np.tile(gz.ravel(), len(xs))]
            )
            dist = igl.signed_distance(pts, verts, faces, lower_bound=lb, upper_bound=ub)[0]
            values[i0 : i0 + len(xs)] = dist.reshape(len(xs), *values.shape[1:])
        return cls(values=np.clip(values, lb, ub), lo=bounds[0], hi=bounds[1])

    @classmethod
    def from_plane(
        cls, bounds: np.ndarray, height: float = 0.0, resolution: int | Sequence[int] = DEFAULT_RESOLUTION
    ) -> SceneSDF:
        """Exact SDF of the half-space ``z <= height`` (the ground plane) on a grid over ``bounds``."""
        bounds = np.asarray(bounds, dtype=np.float64)
        res = (resolution,) * 3 if np.isscalar(resolution) else tuple(resolution)
        z = np.linspace(bounds[0, 2], bounds[1, 2], int(res[2])) - height
        values = np.broadcast_to(z, (int(res[0]), int(res[1]), int(res[2]))).copy()
        return cls(values=values, lo=bounds[0], hi=bounds[1])

    @classmethod
    def from_scene(
        cls, mesh: trimesh.Trimesh, bounds: np.ndarray, resolution: int | Sequence[int] = DEFAULT_RESOLUTION
    ) -> SceneSDF:
        """The mesh's SDF over ``bounds``: :meth:`from_plane` when the mesh is an axis-aligned slab
        (the ground of :func:`mocon.kinematic.scene.plane_mesh`) whose top face is the nearest face to
        every grid point (then its distance is ``z - top`` exactly: the libigl sampling of
        :meth:`from_mesh` took ~8 CPU s of a capture at 256^3), else :meth:`from_mesh`."""
        bounds = np.asarray(bounds, dtype=np.float64)
        top = _slab_top(mesh, bounds)
        if top is None:
            return cls.from_mesh(mesh, bounds=bounds, resolution=resolution)
        return cls.from_plane(bounds, top, resolution=resolution)

    def _tensors(self, dtype: torch.dtype, device: torch.device) -> tuple[torch.Tensor, ...]:
        key = (dtype, device)
        if key not in self._cache:
            # grid_sample wants (N, C, D, H, W) with the last coordinate indexing W: store as (z, y, x).
            grid = torch.as_tensor(self.values, dtype=dtype, device=device).permute(2, 1, 0)[None, None]
            lo = torch.as_tensor(self.lo, dtype=dtype, device=device)
            hi = torch.as_tensor(self.hi, dtype=dtype, device=device)
            self._cache[key] = (grid.contiguous(), lo, hi)
        return self._cache[key]

    def sample(self, points: torch.Tensor) -> torch.Tensor:
        """Signed distance at ``points`` (..., 3), differentiable (trilinear interpolation)."""
        grid, lo, hi = self._tensors(points.dtype, points.device)
        flat = points.reshape(-1, 3)
        clamped = torch.maximum(torch.minimum(flat, hi), lo)
        norm = 2.0 * (clamped - lo) / (hi - lo) - 1.0  # (P, 3) in [-1, 1], order (x, y, z)
        val = F.grid_sample(grid, norm.view(1, -1, 1, 1, 3), mode="bilinear", align_corners=True)
        val = val.view(-1)
        outside = (flat - clamped).norm(dim=-1)
        val = val + torch.sign(val.detach()) * outside
        return val.view(points.shape[:-1])

    def sample_numpy(self, points: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return self.sample(torch.as_tensor(np.asarray(points, dtype=np.float64))).numpy()

    def interaction_loss(self, points: torch.Tensor, sigma: float) -> torch.Tensor:
        """Eq. 4: sum of Geman-McClure-robustified signed distances at ``points``."""
        return geman_mcclure(self.sample(points), sigma).sum()


def _slab_top(mesh: trimesh.Trimesh, bounds: np.ndarray) -> float | None:
    """The top height of ``mesh`` when it is an axis-aligned box whose top face is the nearest face to
    every point of the box ``bounds`` (2, 3); else None.

    Above the top (and inside the footprint) the nearest point of a box is on its top face. A point
    at depth ``d`` below it is nearer the top than the bottom while ``d <= z - bottom`` and nearer
    than the sides while ``d`` is at most its horizontal distance to them: both hold on the whole grid
    when they hold at its lowest points (depth ``top - bounds_z_lo``) and its xy edges."""
    v = np.asarray(mesh.vertices, dtype=np.float64)
    if len(v) != 8 or len(mesh.faces) != 12 or any(len(np.unique(v[:, a].round(12))) != 2 for a in range(3)):
        return None
    lo, hi = v.min(axis=0), v.max(axis=0)
    side = min((bounds[0, :2] - lo[:2]).min(), (hi[:2] - bounds[1, :2]).min())
    depth = max(0.0, hi[2] - bounds[0, 2])
    return float(hi[2]) if side > 0 and depth <= min(side, bounds[0, 2] - lo[2]) else None
