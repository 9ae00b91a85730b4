"""Scene geometry for the fit's interaction term: ground plane, stairs, any triangle mesh.

World frame: Z up, gravity along -Z, the ground plane at ``z = 0`` unless given.

One source of truth: the stairs are the simulator's :class:`mocon.sim.terrain.Stairs` (re-exported
here; ``count`` steps of rise ``height`` and tread ``depth``, ``width`` across, climbing along
``yaw`` from ``origin``, the foot of the first riser). :func:`stairs_terrain` puts them on a floor
plane (a :class:`mocon.sim.terrain.Terrain`, which the simulator builds its geoms from), and
:func:`terrain_mesh` gives the same boxes as a triangle mesh for the SDF, so fit and simulator see the
same steps. :func:`terrain_height` is the walkable height under ``(x, y)`` (metrics, placing clips).
The mesh is a set of overlapping closed boxes; the SDF's winding-number sign makes it one solid (distances
outside it are exact; inside, a point may be nearer an inner face than the true surface).
"""

from __future__ import annotations

import numpy as np
import trimesh

from mocon.errors import MoconError
from mocon.sim.terrain import Plane, Stairs, Terrain

__all__ = [
    "Plane",
    "Stairs",
    "Terrain",
    "load_mesh",
    "plane_mesh",
    "stairs_terrain",
    "terrain_height",
    "terrain_mesh",
]


def plane_mesh(height: float = 0.0, size: float = 2000.0, thickness: float = 2000.0) -> trimesh.Trimesh:
    """The ground as a ``size`` x ``size`` slab centred at the origin whose top face is at ``z = height``,
    as thick as it is wide, so that its top is the nearest face (the half-space's signed distance,
    :meth:`mocon.kinematic.sdf.SceneSDF.from_scene`) on any box well inside its footprint, however deep
    a poor early stage puts the feet (a jump's stage-3 feet reached 2 m below). Wide enough for any view:
    an estimated camera stands at the origin, and on opencv-doc's vtest.avi the person walks 19-21 m
    from it, off the 20 m slab this once was, where the SDF measured the distance to its side and the
    contact and penetration terms held nothing (the fitted feet floated 8-28 cm)."""
    return Plane(z=height).to_trimesh(size=size, thickness=thickness)


def stairs_terrain(stairs: Stairs, floor: bool = True) -> Terrain:
    """The stairs on a floor plane at the height of their origin."""
    return Terrain(parts=((Plane(z=stairs.origin[2]), stairs) if floor else (stairs,)))


def terrain_mesh(scene: Terrain | Stairs | Plane) -> trimesh.Trimesh:
    """Triangle mesh of a terrain (bare stairs get their floor plane)."""
    if isinstance(scene, Stairs):
        scene = stairs_terrain(scene)
    return scene.to_trimesh()


def terrain_height(scene: Terrain | Stairs | Plane):
    """Function ``(x, y) -> z`` of the top surface of the planes and stairs of ``scene``."""
    if isinstance(scene, Stairs):
        scene = stairs_terrain(scene)
    parts = scene.parts if isinstance(scene, Terrain) else (scene,)

    def fn(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        x, y = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        z = np.full(x.shape, -np.inf)
        for p in parts:
            if isinstance(p, Plane):
                z = np.maximum(z, p.z)
            elif isinstance(p, Stairs):
                c, s = np.cos(p.yaw), np.sin(p.yaw)
                dx, dy = x - p.origin[0], y - p.origin[1]
                along, across = c * dx + s * dy, -s * dx + c * dy
                inside = (along >= 0) & (along < p.count * p.depth) & (np.abs(across) <= p.width / 2)
                i = np.clip(np.floor(along / p.depth), 0, p.count - 1)
                z = np.where(inside, np.maximum(z, p.origin[2] + (i + 1) * p.height), z)
            else:
                raise MoconError(f"terrain_height: no height function for {type(p).__name__}")
        return z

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
