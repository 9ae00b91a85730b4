"""Scene geometry for the fit's interaction term: ground plane, stairs, any triangle mesh.

World frame: Z up, gravity along -Z, the ground plane at ``z = 0`` unless given.

Stairs (:class:`Stairs`) climb along +Y: a floor at ``z = base_height`` for ``y < start``, then
``num_steps`` steps of rise ``step_height`` and tread ``step_depth``, then a top landing of depth
``landing_depth``; the flight spans ``x`` in ``[-width/2, width/2]``. Its mesh is one watertight solid
(the side profile extruded along X) down to ``z = base_height - thickness``, so signed distances are
exact inside as well as outside.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from mocon.errors import MoconError


def plane_mesh(height: float = 0.0, size: float = 20.0, thickness: float = 1.0) -> trimesh.Trimesh:
    """The ground as a ``size`` x ``size`` slab whose top face is at ``z = height``."""
    box = trimesh.creation.box(extents=(size, size, thickness))
    box.apply_translation((0.0, 0.0, height - thickness / 2.0))
    return box


def _ear_clip(poly: np.ndarray) -> np.ndarray:
    """Triangulate a simple counter-clockwise polygon (N, 2) by ear clipping; (N - 2, 3) indices."""
    idx = list(range(len(poly)))
    tris: list[tuple[int, int, int]] = []

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    guard = 0
    while len(idx) > 3:
        guard += 1
        if guard > 10 * len(poly) ** 2:
            raise MoconError("stairs profile could not be triangulated")
        n = len(idx)
        for k in range(n):
            i0, i1, i2 = idx[(k - 1) % n], idx[k], idx[(k + 1) % n]
            a, b, c = poly[i0], poly[i1], poly[i2]
            if cross(a, b, c) <= 1e-12:  # reflex or degenerate
                continue
            inside = False
            for j in idx:
                if j in (i0, i1, i2):
                    continue
                p = poly[j]
                if cross(a, b, p) >= -1e-12 and cross(b, c, p) >= -1e-12 and cross(c, a, p) >= -1e-12:
                    inside = True
                    break
            if not inside:
                tris.append((i0, i1, i2))
                del idx[k]
                break
    tris.append((idx[0], idx[1], idx[2]))
    return np.asarray(tris, dtype=np.int64)


@dataclass(frozen=True)
class Stairs:
    """A straight flight of stairs climbing along +Y (see the module docstring)."""

    step_height: float = 0.15
    step_depth: float = 0.3
    num_steps: int = 4
    width: float = 3.0
    start: float = 0.0  # y of the first riser
    floor_depth: float = 2.0  # floor in front of the first riser
    landing_depth: float = 2.0  # flat top after the last riser
    base_height: float = 0.0
    thickness: float = 0.5

    def __post_init__(self) -> None:
        if self.num_steps < 1:
            raise MoconError(f"stairs need at least one step, got {self.num_steps}")
        for name in ("step_depth", "width", "thickness", "floor_depth", "landing_depth"):
            if getattr(self, name) <= 0:
                raise MoconError(f"stairs: '{name}' must be positive, got {getattr(self, name)}")

    def profile(self) -> np.ndarray:
        """The side profile as a counter-clockwise polygon in the (y, z) plane."""
        h, d, n = self.step_height, self.step_depth, self.num_steps
        y0, zb = self.start, self.base_height
        bottom = zb - self.thickness
        y_end = y0 + n * d + self.landing_depth
        pts = [(y0 - self.floor_depth, bottom), (y_end, bottom), (y_end, zb + n * h)]
        # Walk back down the steps from the top landing to the floor (keeps the polygon CCW).
        for i in range(n, 0, -1):
            pts.append((y0 + (i - 1) * d, zb + i * h))
            pts.append((y0 + (i - 1) * d, zb + (i - 1) * h))
        pts.append((y0 - self.floor_depth, zb))
        return np.asarray(pts, dtype=np.float64)

    def mesh(self) -> trimesh.Trimesh:
        """Watertight triangle mesh of the stairs (with floor and top landing)."""
        prof = self.profile()
        tris = _ear_clip(prof)
        n = len(prof)
        x0, x1 = -self.width / 2.0, self.width / 2.0
        # Vertices: profile at x0 (0..n-1) and at x1 (n..2n-1); profile (y, z) -> (x, y, z).
        verts = np.concatenate(
            [np.column_stack([np.full(n, x0), prof]), np.column_stack([np.full(n, x1), prof])]
        )
        # Profile CCW in (y, z) seen from +X, so the cap at x1 faces +X with that order.
        faces = [tris[:, ::-1], tris + n]
        for i in range(n):
            j = (i + 1) % n
            faces.append(np.array([[i, j, j + n], [i, j + n, i + n]]))
        mesh = trimesh.Trimesh(verts, np.concatenate(faces), process=True)
        trimesh.repair.fix_normals(mesh)
        return mesh

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Height of the walkable surface under ``(x, y)`` (the stairs' floor outside the flight)."""
        y = np.asarray(y, dtype=np.float64)
        steps = np.clip(np.floor((y - self.start) / self.step_depth) + 1, 0, self.num_steps)
        return self.base_height + steps * self.step_height + 0.0 * np.asarray(x, dtype=np.float64)


def flat_height(height: float = 0.0):
    """Height function ``(x, y) -> z`` of a flat ground at ``height``."""

    def fn(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.full(np.broadcast(np.asarray(x), np.asarray(y)).shape, float(height))

    return fn


def load_mesh(path: str) -> trimesh.Trimesh:
    """Read a scene mesh (any format trimesh reads); several geometries are merged into one mesh."""
    try:
        loaded = trimesh.load(path, force="mesh")
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise MoconError(f"{path}: not a readable mesh ({exc})") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise MoconError(f"{path}: no triangles in the mesh")
    return loaded
