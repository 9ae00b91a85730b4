"""The physical character: a humanoid built from a body shape (the simulator package writes its MJCF;
this one imports no simulator).

Tree. The SMPL tree restricted to :data:`mocon.body.skeleton.PHYSICAL_JOINTS`: a free root (the pelvis),
17 ball joints and 2 fixed wrists; feet and hands are merged into the ankle and wrist links, so
``nq = 7 + 17 * 4 = 75``, ``nv = 6 + 17 * 3 = 57``. Every MuJoCo body is named after the SMPL joint it
carries (``pelvis``, ``left_hip``, ...), every joint after the paper's joint name (``root``,
``left_hip``, ``lower_back``, ...), and the bodies are written depth first in the order that makes
MuJoCo's joint order the order of :data:`~mocon.body.skeleton.MOVABLE_JOINTS` (the 51-D target).

Frames. Each body's frame is the SMPL joint frame: axes of SMPL's canonical rest frame (+Y up, facing
+Z, left +X), origin at the joint, identity joint rotations = the rest (T-) pose. So a ball joint's
quaternion *is* the SMPL local rotation of that joint, and the root's free-joint quaternion is the SMPL
global orientation. The world is Z-up: in ``qpos0`` the root quaternion is
:data:`CANONICAL_TO_WORLD`, +90 deg about X (canonical up +Y -> world +Z, facing +Z -> world -Y, left
+X -> world +X), the AMASS convention, and the pelvis stands at the height that puts the lowest point
of the feet on z = 0.

Links. For SMPL joint ``j`` the link is the flesh box ``link_boxes(shape)`` gives for ``j`` (the ankle's
box is united with the foot's, the wrist's with the hand's). The geometry type comes from the
paper's table (``config/character.yaml``): ``box`` = that box; ``sphere`` of radius the median half
extent, at the box centre; ``capsule`` along the box's longest axis, radius the mean of the two other
half extents, ending at the box faces. Masses, Kp, Kd and force limits are the table's, the centre of
mass at the box centre; the total is 53.5 kg for every shape. The inertia is that of the link's shape
with the table's mass (:func:`shape_inertia`; ``inertia: shape``): the table's 0.001 kg m^2 entries are
a URDF placeholder that PyBullet's ``loadURDF`` replaces by the collision shape's inertia unless told
otherwise, so the paper's character had the inertia of its shapes (a number for ``inertia`` gives every
link that diagonal instead).

Joint limits. The table "limitations of joint rotations for CMA-ES" bounds the *correction* added to a
reference pose by the sampler, not the joint itself (a reference knee at 1.2 rad plus a correction of
1.0 is a legal 2.2 rad knee; a ball joint's MuJoCo range is a single cone angle anyway), so the
character has no joint range limits; the sampler applies the bounds
(:func:`mocon.control.samplers.correction_bounds`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mocon import config as cfg
from mocon.body.model import BodyModel, LinkBoxes
from mocon.body.skeleton import (
    JOINT_NAMES,
    NUM_JOINTS,
    PARENTS,
    PHYSICAL_JOINTS,
)
from mocon.errors import MoconError

# wxyz quaternion of +90 deg about X: SMPL's canonical Y-up frame -> the Z-up world.
CANONICAL_TO_WORLD = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0])

# SMPL joints merged into a physical link (no DOF): feet into ankles, hands into wrists.
MERGED_INTO = {10: 7, 11: 8, 22: 20, 23: 21}


@dataclass(frozen=True)
class Link:
    """One rigid body of the character, in its parent's (SMPL joint) frame, canonical axes."""

    smpl: int  # SMPL joint index the body carries; the body is named JOINT_NAMES[smpl]
    parent: int  # SMPL index of the parent body, -1 for the pelvis
    joint: str  # the paper's joint name, key into config/character.yaml ("root" for the pelvis)
    kind: str  # "free", "ball" or "fixed"
    offset: np.ndarray  # (3,) body origin relative to the parent body origin
    geom: str  # "box", "sphere" or "capsule"
    box_center: np.ndarray  # (3,) flesh box centre relative to the body origin
    box_half: np.ndarray  # (3,) flesh box half extents
    mass: float
    inertia: np.ndarray  # (3,) diagonal inertia at the box centre (canonical axes)
    kp: float | None
    kd: float | None
    force_limit: float | None

    @property
    def name(self) -> str:
        return JOINT_NAMES[self.smpl]

    def lowest_canonical_y(self, origin: np.ndarray) -> float:
        """Lowest canonical-Y point of the geometry when the body origin is at ``origin`` (rest pose)."""
        c, h = origin + self.box_center, self.box_half
        if self.geom == "box":
            return float(c[1] - h[1])
        if self.geom == "sphere":
            return float(c[1] - np.median(h))
        axis, r, half_len = fitted_capsule(h)
        return float(c[1] - (half_len if axis == 1 else 0.0) - r)


GEOMETRIES = ("box", "sphere", "capsule")


def fitted_capsule(half: np.ndarray) -> tuple[int, float, float]:
    """(axis, radius, half length of the cylinder) of the capsule fitted in a box of half extents
    ``half``: along the longest axis, radius the mean of the two other half extents, ending at the faces."""
    axis = int(np.argmax(half))
    r = float(min(np.mean([half[k] for k in range(3) if k != axis]), half[axis]))
    return axis, r, max(float(half[axis]) - r, 1e-4)


def shape_inertia(geom: str, half: np.ndarray, mass: float) -> np.ndarray:
    """(3,) principal inertia (kg m^2, about the centre, canonical axes) of a solid of uniform density.

    box of half extents ``(a, b, c)``: ``I_x = m (b^2 + c^2) / 3`` (and cyclic); sphere of radius
    ``r`` (the median half extent): ``I = 2 m r^2 / 5``; capsule of radius ``r`` and cylinder half
    length ``h`` (:func:`fitted_capsule`), mass split by volume between the cylinder ``m_c`` and the two
    hemispheres ``m_s``: ``I_axis = m_c r^2 / 2 + 2 m_s r^2 / 5``,
    ``I_perp = m_c (r^2 / 4 + h^2 / 3) + m_s (2 r^2 / 5 + h^2 + 3 h r / 4)``.
    This is MuJoCo's ``inertiafromgeom``; PyBullet's ``loadURDF`` computes the same for boxes and
    spheres and takes a capsule's bounding box (1-2x these values), so the paper's character had about
    the inertia of its shapes (its table's 0.001 is a URDF placeholder that PyBullet replaces).
    """
    h = np.asarray(half, dtype=np.float64)
    if geom == "box":
        sq = h**2
        return mass / 3.0 * np.array([sq[1] + sq[2], sq[0] + sq[2], sq[0] + sq[1]])
    if geom == "sphere":
        return np.full(3, 0.4 * mass * float(np.median(h)) ** 2)
    if geom == "capsule":
        axis, r, hl = fitted_capsule(h)
        v_cyl, v_sph = np.pi * r**2 * 2 * hl, 4.0 / 3.0 * np.pi * r**3
        mc, ms = mass * v_cyl / (v_cyl + v_sph), mass * v_sph / (v_cyl + v_sph)
        along = mc * r**2 / 2 + ms * 0.4 * r**2
        perp = mc * (r**2 / 4 + hl**2 / 3) + ms * (0.4 * r**2 + hl**2 + 0.75 * hl * r)
        out = np.full(3, perp)
        out[axis] = along
        return out
    raise MoconError(f"character config: unknown geometry {geom!r}; expected one of {', '.join(GEOMETRIES)}")


@dataclass(frozen=True)
class Character:
    """A humanoid of one body shape: the rest skeleton, its links and the config (the tables and the
    simulator settings, which the simulator reads)."""

    rest_joints: np.ndarray  # (24, 3) canonical rest joint positions (the body model's, for shape)
    links: tuple[Link, ...]  # pelvis first, then depth first in MOVABLE_JOINTS order
    shape: np.ndarray  # the body-model shape vector it was built for
    body_model: str  # id of the body model the shape belongs to
    standing_height: float  # pelvis height of the rest pose with the feet's lowest point on z = 0
    config: dict[str, Any] = field(repr=False, compare=False)

    @property
    def total_mass(self) -> float:
        return float(sum(link.mass for link in self.links))

    def bone_lengths(self) -> np.ndarray:
        """(24,) distance of every joint to its parent in the rest skeleton (0 for the pelvis)."""
        out = np.zeros(NUM_JOINTS)
        for j in range(1, NUM_JOINTS):
            out[j] = float(np.linalg.norm(self.rest_joints[j] - self.rest_joints[PARENTS[j]]))
        return out


def _as_np(x: Any) -> np.ndarray:
    if hasattr(x, "detach"):
        x = x.detach().cpu().numpy()
    return np.asarray(x, dtype=np.float64)


def character_config() -> dict[str, Any]:
    """The character tables (``config/character.yaml``)."""
    return cfg.load("character")


def build_character(body: BodyModel, shape: Any = None, *, config: dict[str, Any] | None = None) -> Character:
    """The character for ``shape`` (default: the body model's zero shape) of ``body``."""
    import torch

    if shape is None:
        shape = body.zero_shape()
    shape_t = torch.as_tensor(np.asarray(_as_np(shape)), dtype=torch.float64)
    with torch.no_grad():
        rest = _as_np(body.rest_joints(shape_t))
        boxes = body.link_boxes(shape_t)
    return character_from_arrays(
        rest, boxes, shape=_as_np(shape_t), body_model=getattr(body, "model_id", "unknown"), config=config
    )


def character_from_arrays(
    rest_joints: Any,
    link_boxes: LinkBoxes,
    *,
    shape: Any = (),
    body_model: str = "unknown",
    config: dict[str, Any] | None = None,
) -> Character:
    """The character from a rest skeleton (24, 3) and per-joint flesh boxes (canonical frame)."""
    conf = character_config() if config is None else config
    rest = _as_np(rest_joints)
    centers, halves = _as_np(link_boxes.center), np.abs(_as_np(link_boxes.half_extents))
    if rest.shape != (NUM_JOINTS, 3) or centers.shape != (NUM_JOINTS, 3) or halves.shape != (NUM_JOINTS, 3):
        raise MoconError("body model must give (24, 3) rest joints and link boxes")
    if not (np.isfinite(rest).all() and np.isfinite(centers).all() and np.isfinite(halves).all()):
        raise MoconError("body model gave a non-finite rest skeleton or link boxes")

    # Flesh box of each physical link, relative to its joint; merged joints are united into it.
    box_lo = centers - halves
    box_hi = centers + halves
    for child, parent in MERGED_INTO.items():
        off = rest[child] - rest[parent]
        box_lo[parent] = np.minimum(box_lo[parent], box_lo[child] + off)
        box_hi[parent] = np.maximum(box_hi[parent], box_hi[child] + off)
    box_c = (box_lo + box_hi) / 2
    box_h = np.maximum((box_hi - box_lo) / 2, 1e-3)

    tables = conf["joints"]
    inertia_mode = conf["inertia"]
    if inertia_mode != "shape" and not (isinstance(inertia_mode, (int, float)) and inertia_mode > 0):
        raise MoconError(
            f"character config: 'inertia' must be 'shape' or a positive number, got {inertia_mode!r}"
        )

    def make(smpl: int, joint: str, kind: str) -> Link:
        row = tables[joint]
        parent = PARENTS[smpl] if smpl else -1
        offset = rest[smpl] - rest[parent] if parent >= 0 else np.zeros(3)
        geom, mass = str(row["geometry"]), float(row["mass"])
        if geom not in GEOMETRIES:
            raise MoconError(
                f"character config: joint {joint!r} has unknown geometry {geom!r}; "
                f"expected one of {', '.join(GEOMETRIES)}"
            )
        inertia = (
            shape_inertia(geom, box_h[smpl], mass)
            if inertia_mode == "shape"
            else np.full(3, float(inertia_mode))
        )
        return Link(
            smpl=smpl,
            parent=parent,
            joint=joint,
            kind=kind,
            offset=offset,
            geom=geom,
            box_center=box_c[smpl],
            box_half=box_h[smpl],
            mass=mass,
            inertia=inertia,
            kp=None if row["kp"] is None else float(row["kp"]),
            kd=None if row["kd"] is None else float(row["kd"]),
            force_limit=None if row["force_limit"] is None else float(row["force_limit"]),
        )

    links = [make(0, "root", "free")]
    links += [make(j.smpl, j.name, "ball" if j.movable else "fixed") for j in PHYSICAL_JOINTS]
    total = sum(link.mass for link in links)
    want = float(conf["properties"]["total_mass"])
    if abs(total - want) > 1e-9:
        raise MoconError(f"character config: link masses sum to {total} kg, the table says {want} kg")

    lowest = min(link.lowest_canonical_y(rest[link.smpl]) for link in links)
    standing = float(rest[0, 1] - lowest)
    return Character(
        rest_joints=rest,
        links=tuple(links),
        shape=_as_np(shape).reshape(-1),
        body_model=body_model,
        standing_height=standing,
        config=conf,
    )
