"""Terrain the character stands on, emitted as MJCF (assets + worldbody geoms) in the Z-up world.

Every terrain object has ``asset_xml()`` and ``worldbody_xml()``; :class:`Terrain` combines several.
Geoms use the ``terrain`` default class written by :mod:`mocon.sim.mjcf` (contact bits,
friction 0.9 / rolling 0.3, restitution 0).

* :class:`Plane`: infinite ground at height ``z``.
* :class:`Stairs`: ``count`` solid steps of ``height`` x ``depth`` x ``width`` going up along the
  direction ``yaw`` (radians about Z, 0 = +X) from ``origin`` (the foot of the first step's front).
* :class:`Heightfield`: a (rows, cols) grid of heights in metres over ``size`` (x, y) metres centred at
  ``origin``; row ``i`` lies at y = origin_y - size_y/2 + i * size_y / (rows - 1), column ``j`` likewise
  along x (MuJoCo's hfield convention).
* :class:`MeshTerrain`: any triangle mesh (OBJ/PLY/STL/... via trimesh) placed by ``pos``, ``quat``
  (wxyz) and ``scale``. MuJoCo collides with the convex hull of a mesh geom, so the mesh is split into
  one thin convex prism per triangle (the triangle extruded by ``thickness`` against its normal): the
  surface is exact, concave scenes work, and the cost grows with the face count (simplify big scans).

``Plane``, ``Stairs`` and ``Terrain`` also give their geometry as a ``trimesh.Trimesh``
(``to_trimesh()``: the same boxes as the geoms; the plane as a finite slab), so the kinematic fit's
scene SDF sees the steps the simulator collides with.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mocon.errors import MoconError


def _f(x: float) -> str:
    return f"{float(x):.9g}"


def _v(v: Iterable[float]) -> str:
    return " ".join(_f(x) for x in v)


@dataclass(frozen=True)
class Plane:
    z: float = 0.0
    name: str = "floor"

    def asset_xml(self) -> str:
        return ""

    def worldbody_xml(self) -> str:
        pos = f"0 0 {_f(self.z)}"
        return f'    <geom name="{self.name}" class="terrain" type="plane" pos="{pos}" size="0 0 1"/>'

    def to_trimesh(self, size: float = 2000.0, thickness: float = 1.0):
        """A ``size`` x ``size`` slab centred at the origin whose top face is the plane (wide enough for
        a person far from the origin, e.g. 20 m from an estimated camera standing there)."""
        import trimesh

        box = trimesh.creation.box(extents=(size, size, thickness))
        box.apply_translation((0.0, 0.0, self.z - thickness / 2.0))
        return box


@dataclass(frozen=True)
class Stairs:
    height: float = 0.15  # rise of one step (m)
    depth: float = 0.3  # run of one step (m)
    count: int = 4
    width: float = 2.0  # across the stairs (m)
    origin: tuple[float, float, float] = (0.5, 0.0, 0.0)  # centre of the first step's front edge, floor
    yaw: float = 0.0  # direction of ascent, radians about +Z from +X
    name: str = "stairs"

    def __post_init__(self) -> None:
        if self.height <= 0 or self.depth <= 0 or self.width <= 0 or self.count < 1:
            raise MoconError("stairs need positive height, depth, width and at least one step")

    def step_top(self, i: int) -> float:
        """World height of the top of step ``i`` (0-based)."""
        return self.origin[2] + (i + 1) * self.height

    def asset_xml(self) -> str:
        return ""

    def worldbody_xml(self) -> str:
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        quat = (np.cos(self.yaw / 2), 0.0, 0.0, np.sin(self.yaw / 2))
        out = []
        for i in range(self.count):
            top = (i + 1) * self.height
            along = (i + 0.5) * self.depth
            pos = np.array([self.origin[0] + c * along, self.origin[1] + s * along, self.origin[2] + top / 2])
            size = (self.depth / 2, self.width / 2, top / 2)
            out.append(
                f'    <geom name="{self.name}_{i}" class="terrain" type="box" pos="{_v(pos)}" '
                f'quat="{_v(quat)}" size="{_v(size)}"/>'
            )
        return "\n".join(out)

    def to_trimesh(self):
        """The step boxes of :meth:`worldbody_xml` as one mesh (overlapping closed boxes)."""
        import trimesh

        c, s = np.cos(self.yaw), np.sin(self.yaw)
        boxes = []
        for i in range(self.count):
            top = (i + 1) * self.height
            along = (i + 0.5) * self.depth
            tf = np.eye(4)
            tf[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
            tf[:3, 3] = (self.origin[0] + c * along, self.origin[1] + s * along, self.origin[2] + top / 2)
            boxes.append(trimesh.creation.box(extents=(self.depth, self.width, top), transform=tf))
        return trimesh.util.concatenate(boxes)


@dataclass(frozen=True)
class Heightfield:
    heights: np.ndarray  # (rows, cols) metres
    size: tuple[float, float] = (4.0, 4.0)  # extent along x, y (m)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    base: float = 0.1  # thickness of the solid below the lowest point (m)
    name: str = "hfield"

    def __post_init__(self) -> None:
        h = np.asarray(self.heights, dtype=np.float64)
        if h.ndim != 2 or min(h.shape) < 2 or not np.isfinite(h).all():
            raise MoconError("heightfield heights must be a finite (rows, cols) grid with rows, cols >= 2")
        object.__setattr__(self, "heights", h)

    def asset_xml(self) -> str:
        h = self.heights
        lo, hi = float(h.min()), float(h.max())
        span = max(hi - lo, 1e-6)
        # MuJoCo's first elevation row lies at +y (checked with mj_ray): flip to our row order.
        elev = ((h - lo) / span)[::-1]
        rows, cols = h.shape
        size = (self.size[0] / 2, self.size[1] / 2, span, self.base)
        return (
            f'    <hfield name="{self.name}" nrow="{rows}" ncol="{cols}" size="{_v(size)}" '
            f'elevation="{_v(elev.reshape(-1))}"/>'
        )

    def worldbody_xml(self) -> str:
        lo = float(self.heights.min())
        pos = (self.origin[0], self.origin[1], self.origin[2] + lo)
        attrs = f'type="hfield" hfield="{self.name}" pos="{_v(pos)}"'
        return f'    <geom name="{self.name}" class="terrain" {attrs}/>'


@dataclass(frozen=True)
class MeshTerrain:
    vertices: np.ndarray  # (V, 3) in the mesh's own frame
    faces: np.ndarray  # (F, 3) vertex indices
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)  # wxyz
    scale: float = 1.0
    thickness: float = 0.05  # extrusion of each triangle below the surface (m)
    name: str = "mesh"

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=np.float64)
        f = np.asarray(self.faces, dtype=np.int64)
        if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
            raise MoconError("mesh terrain needs (V, 3) vertices and (F, 3) triangle faces")
        if f.min() < 0 or f.max() >= len(v):
            raise MoconError("mesh terrain faces index missing vertices")
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)

    @classmethod
    def load(cls, path: str | os.PathLike[str], **kwargs) -> MeshTerrain:
        """Read a triangle mesh file (any format trimesh reads: OBJ, PLY, STL, GLB, OFF)."""
        import trimesh

        try:
            mesh = trimesh.load(str(path), force="mesh", process=False)
        except (OSError, ValueError) as exc:
            raise MoconError(f"{path}: not a readable mesh ({exc})") from None
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            raise MoconError(f"{path}: no triangles in the mesh")
        return cls(np.asarray(mesh.vertices), np.asarray(mesh.faces), **kwargs)

    def world_vertices(self) -> np.ndarray:
        w, x, y, z = self.quat
        n = np.sqrt(w * w + x * x + y * y + z * z)
        w, x, y, z = w / n, x / n, y / n, z / n
        rot = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )
        return self.vertices * self.scale @ rot.T + np.asarray(self.pos)

    def _prisms(self) -> list[np.ndarray]:
        v = self.world_vertices()
        tri = v[self.faces]  # (F, 3, 3)
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        area2 = np.linalg.norm(normal, axis=1)
        keep = area2 > 1e-12
        normal = normal[keep] / area2[keep, None]
        tri = tri[keep]
        return [np.concatenate([t, t - self.thickness * n], axis=0) for t, n in zip(tri, normal, strict=True)]

    def asset_xml(self) -> str:
        out = []
        for i, p in enumerate(self._prisms()):
            out.append(f'    <mesh name="{self.name}_{i}" vertex="{_v(p.reshape(-1))}"/>')
        return "\n".join(out)

    def worldbody_xml(self) -> str:
        n = len(self._prisms())
        return "\n".join(
            f'    <geom name="{self.name}_{i}" class="terrain" type="mesh" mesh="{self.name}_{i}"/>'
            for i in range(n)
        )


@dataclass(frozen=True)
class Terrain:
    """Several terrain pieces in one world (e.g. a floor plane and stairs on it)."""

    parts: Sequence[Plane | Stairs | Heightfield | MeshTerrain] = field(default_factory=lambda: (Plane(),))

    def asset_xml(self) -> str:
        return "\n".join(x for x in (p.asset_xml() for p in self.parts) if x)

    def worldbody_xml(self) -> str:
        return "\n".join(x for x in (p.worldbody_xml() for p in self.parts) if x)

    def to_trimesh(self):
        """The parts that have ``to_trimesh`` (planes, stairs) as one mesh."""
        import trimesh

        meshes = [p.to_trimesh() for p in self.parts if hasattr(p, "to_trimesh")]
        if not meshes:
            raise MoconError("terrain has no part with a triangle mesh (planes, stairs)")
        return trimesh.util.concatenate(meshes)


def ground_height(terrain: Any) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The height function ``(x, y) -> z`` of a terrain (any of this module's): the highest terrain
    surface that a vertical ray through ``(x, y)`` meets (``mujoco.mj_ray`` on a model of the terrain
    alone), or z = 0 where it meets none. What :mod:`mocon.eval.metrics` takes as ``ground``."""
    import mujoco

    xml = (
        '<mujoco><default><default class="terrain"><geom/></default></default>'
        f"<asset>{terrain.asset_xml()}</asset><worldbody>{terrain.worldbody_xml()}</worldbody></mujoco>"
    )
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    top, down, hit = 1.0e3, np.array([0.0, 0.0, -1.0]), np.zeros(1, dtype=np.int32)

    def height(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        x, y = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        z = np.zeros(x.size)
        for i, (xi, yi) in enumerate(zip(x.ravel(), y.ravel(), strict=True)):
            dist = mujoco.mj_ray(model, data, np.array([xi, yi, top]), down, None, 1, -1, hit)
            if dist >= 0:
                z[i] = top - dist
        return z.reshape(x.shape)

    return height
