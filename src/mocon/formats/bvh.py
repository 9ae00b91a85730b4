"""BVH files, read and written through the ``bvhio`` library.

BVH semantics (what ``bvhio`` implements): joint ``j``'s world transform is its parent's times
``translate(offset_j) * R_j``, with ``R_j`` the product of its rotation channels in the order listed
(intrinsic; ``Zrotation Xrotation Yrotation`` is ``R_z R_x R_y``), angles in degrees; the root's
position channels replace its offset. This is exactly the forward kinematics of
:mod:`mocon.body.kinematics` with ``offset_j = rest_j - rest_parent``.

Writing (:func:`write_bvh`): the SMPL 24-joint hierarchy with SMPL joint names, offsets from a rest
skeleton (24, 3) given in SMPL's canonical frame, 3 rotation channels per joint (``ZXY`` or ``XYZ``)
plus the root's 3 position channels (``rest[0] + trans``), ``Frame Time`` = 1 / fps. BVH files are
Y-up by convention, so by default (``up="y"``) the Z-up world is carried back to Y-up by
``W^T`` (``W = R_x(+90 deg)``), which leaves the person upright in animation tools; ``up="z"`` writes
the world as it is. ``scale`` multiplies lengths (100 for centimetres). ``bvhio`` converts angles in
single precision: joint positions survive a round trip to ~1e-6 m, ~1e-4 m for a rotation within a
hair of the middle channel's +-90 deg (gimbal lock; e.g. an upright root written Z-up in ``ZXY``).

Reading (:func:`read_bvh`): joints are matched to SMPL joints by name (SMPL names in any case, with
or without ``L_``/``R_`` prefixes, and common mocap names: ``Hips``, ``LeftUpLeg``, ``LeftLeg``,
``LeftFoot``, ``LeftToeBase``, ``Neck``, ``Head``, ``LeftShoulder``, ``LeftArm``, ``LeftForeArm``,
``LeftHand``; namespace prefixes such as ``mixamorig:`` are dropped). The spine is matched by place,
not name (``Spine1`` means different things in SMPL and Mixamo): of the joints strictly between the
pelvis and the neck, the lowest becomes ``spine1``, the highest ``spine3`` and the middle one
``spine2``; others are folded in (their rotations reach the mapped joints through world rotations).
The rotations are carried onto the SMPL tree by :mod:`mocon.formats.retarget`
(bone-direction match); the file's rest pose is taken to be upright along +Y, turned about Y so that
its left hip lies towards +X (SMPL's canonical frame). By default the
target rest skeleton is the file's own (so a file written by :func:`write_bvh` reads back to the same
joint positions); pass ``rest`` to retarget onto another skeleton.
"""

from __future__ import annotations

import math
import os
import re
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from mocon.body.skeleton import JOINT_INDEX, JOINT_NAMES, NUM_JOINTS, PARENTS, children
from mocon.errors import MoconError
from mocon.fileio import atomic_path
from mocon.formats.retarget import Y_UP_TO_Z_UP, retarget
from mocon.motion import Motion

with warnings.catch_warnings():  # bvhio imports PyGLM as "glm", which PyGLM now flags
    warnings.simplefilter("ignore", PendingDeprecationWarning)
    import glm
    from bvhio import BvhContainer, BvhJoint, Pose, readAsBvh, writeBvh

ORDERS = ("ZXY", "XYZ")

# Common mocap joint names (lower case, prefixes removed) -> SMPL joint names.
_COMMON_NAMES: dict[str, str] = {
    "hips": "pelvis", "hip": "pelvis", "root": "pelvis", "pelvis": "pelvis",
    "leftupleg": "left_hip", "lefthip": "left_hip", "leftthigh": "left_hip", "lhip": "left_hip",
    "leftleg": "left_knee", "leftknee": "left_knee", "leftshin": "left_knee", "lknee": "left_knee",
    "leftfoot": "left_ankle", "leftankle": "left_ankle", "lankle": "left_ankle",
    "lefttoebase": "left_foot", "lefttoe": "left_foot", "lefttoes": "left_foot", "lfoot": "left_foot",
    "rightupleg": "right_hip", "righthip": "right_hip", "rightthigh": "right_hip", "rhip": "right_hip",
    "rightleg": "right_knee", "rightknee": "right_knee", "rightshin": "right_knee", "rknee": "right_knee",
    "rightfoot": "right_ankle", "rightankle": "right_ankle", "rankle": "right_ankle",
    "righttoebase": "right_foot", "righttoe": "right_foot", "righttoes": "right_foot", "rfoot": "right_foot",
    "neck": "neck", "head": "head",
    "leftshoulder": "left_collar", "leftcollar": "left_collar", "leftclavicle": "left_collar",
    "lcollar": "left_collar",
    "leftarm": "left_shoulder", "leftupperarm": "left_shoulder", "lshoulder": "left_shoulder",
    "leftforearm": "left_elbow", "leftlowerarm": "left_elbow", "leftelbow": "left_elbow",
    "lelbow": "left_elbow",
    "lefthand": "left_wrist", "leftwrist": "left_wrist", "lwrist": "left_wrist",
    "rightshoulder": "right_collar", "rightcollar": "right_collar", "rightclavicle": "right_collar",
    "rcollar": "right_collar",
    "rightarm": "right_shoulder", "rightupperarm": "right_shoulder", "rshoulder": "right_shoulder",
    "rightforearm": "right_elbow", "rightlowerarm": "right_elbow", "rightelbow": "right_elbow",
    "relbow": "right_elbow",
    "righthand": "right_wrist", "rightwrist": "right_wrist", "rwrist": "right_wrist",
}  # fmt: skip
_SPINE = ("spine1", "spine2", "spine3")


def smpl_joint_name(name: str) -> str | None:
    """SMPL joint name for a BVH (or other mocap skeleton's) joint name; None for spine and unknown joints."""
    base = name.rsplit(":", 1)[-1].rsplit("|", 1)[-1]
    low = base.lower()
    if low in _SPINE:  # spine joints are assigned by their place in the chain (_fill_spine)
        return None
    if low in JOINT_INDEX:
        return low
    m = re.fullmatch(r"([lr])_(.+)", low)  # SMPL exports: L_Hip, R_Knee, ...
    if m:
        cand = f"{'left' if m.group(1) == 'l' else 'right'}_{m.group(2)}"
        if cand in JOINT_INDEX:
            return cand
    return _COMMON_NAMES.get(low.replace("_", "").replace(" ", ""))


def _to_world_up(up: str) -> np.ndarray:
    """Rotation from the file's world to our Z-up world."""
    if up == "y":
        return Y_UP_TO_Z_UP
    if up == "z":
        return np.eye(3)
    raise MoconError(f"BVH up axis must be 'y' or 'z', got {up!r}")


def write_bvh(
    path: str | os.PathLike[str],
    motion: Motion,
    rest: np.ndarray,
    order: str = "ZXY",
    up: str = "y",
    scale: float = 1.0,
) -> None:
    """Write ``motion`` as a BVH on the SMPL hierarchy with offsets from ``rest`` (24, 3), atomically."""
    order = order.upper()
    if order not in ORDERS:
        raise MoconError(f"BVH rotation order must be one of {ORDERS}, got {order!r}")
    rest = np.asarray(rest, dtype=np.float64)
    if rest.shape != (NUM_JOINTS, 3) or not np.isfinite(rest).all():
        raise MoconError(f"rest skeleton must be finite ({NUM_JOINTS}, 3), got {rest.shape}")
    w = _to_world_up(up)
    t = motion.num_frames
    local = Rotation.from_rotvec(motion.poses.reshape(-1, 3)).as_quat().reshape(t, NUM_JOINTS, 4)  # xyzw
    root_rot = Rotation.from_matrix(w.T) * Rotation.from_rotvec(motion.poses[:, 0])
    local[:, 0] = root_rot.as_quat()
    root_pos = (rest[0] + motion.trans) @ w * scale  # rows: W^T x

    joints: list[BvhJoint] = []
    for j in range(NUM_JOINTS):
        offset = (rest[j] - rest[PARENTS[j]]) * scale if j else root_pos[0]
        bj = BvhJoint(JOINT_NAMES[j], glm.vec3(*map(float, offset)))
        bj.Channels = [f"{a}rotation" for a in order]
        if j == 0:
            bj.Channels = ["Xposition", "Yposition", "Zposition", *bj.Channels]
        if not children(j):
            bone = rest[j] - rest[PARENTS[j]]
            bj.EndSite = glm.vec3(*map(float, 0.1 * scale * bone / max(np.linalg.norm(bone), 1e-9)))
        for f in range(t):
            x, y, z, qw = local[f, j]
            pos = root_pos[f] if j == 0 else offset
            bj.Keyframes.append(Pose(glm.vec3(*map(float, pos)), glm.quat(qw, x, y, z)))
        joints.append(bj)
        if j:
            joints[PARENTS[j]].Children.append(bj)
    with atomic_path(path) as tmp:
        writeBvh(str(tmp), BvhContainer(joints[0], t, 1.0 / motion.fps))


def _prescan(path: Path) -> tuple[int, list[int]]:
    """Check the layout bvhio relies on (it loops forever on a truncated file); return frames, row sizes."""
    try:
        lines = [ln.split() for ln in path.read_text().splitlines()]
    except (OSError, UnicodeDecodeError) as exc:
        raise MoconError(f"{path}: not a readable BVH file ({exc})") from None
    lines = [ln for ln in lines if ln]
    if not lines or lines[0][0] != "HIERARCHY":
        raise MoconError(f"{path}: field 'HIERARCHY' missing at the start")
    try:
        m = next(i for i, ln in enumerate(lines) if ln[0] == "MOTION")
    except StopIteration:
        raise MoconError(f"{path}: field 'MOTION' missing (truncated hierarchy?)") from None
    head = [tok for ln in lines[:m] for tok in ln]
    if head.count("{") != head.count("}") or head.count("{") == 0:
        raise MoconError(f"{path}: unbalanced braces in the hierarchy")
    if len(lines) < m + 3 or lines[m + 1][0] != "Frames:" or lines[m + 2][:2] != ["Frame", "Time:"]:
        raise MoconError(f"{path}: fields 'Frames:' and 'Frame Time:' must follow MOTION")
    try:
        frames = int(lines[m + 1][1])
        frame_time = float(lines[m + 2][2])
    except (IndexError, ValueError):
        raise MoconError(f"{path}: fields 'Frames:' / 'Frame Time:' are not numbers") from None
    if frames < 1:
        raise MoconError(f"{path}: field 'Frames' must be at least 1, got {frames}")
    if not (math.isfinite(frame_time) and frame_time > 0):
        raise MoconError(f"{path}: field 'Frame Time' must be positive, got {frame_time}")
    rows = lines[m + 3 :]
    if len(rows) < frames:
        raise MoconError(f"{path}: field 'Frames' claims {frames} frames, the file has {len(rows)}")
    return frames, [len(r) for r in rows[:frames]]


def _read_source(p: Path, scale: float):
    """The BVH's own skeleton: joints (file order), parents, offsets (x ``scale``), (n, T, 3, 3) world
    rotations and (T, 3) root positions (x ``scale``) in the file's frame, and the frame time."""
    if not p.is_file():
        raise MoconError(f"{p}: no such file")
    frames, row_sizes = _prescan(p)
    try:
        skeleton = readAsBvh(str(p), loadKeyFrames=False)
        n_channels = sum(len(entry[0].Channels) for entry in skeleton.Root.layout())
        for i, n in enumerate(row_sizes):
            if n != n_channels:
                raise MoconError(f"{p}: frame {i} has {n} values, the hierarchy has {n_channels} channels")
        container = readAsBvh(str(p))
    except (SyntaxError, ValueError, IndexError, TypeError) as exc:
        if isinstance(exc, MoconError):
            raise
        raise MoconError(f"{p}: not a valid BVH file ({exc.args[0] if exc.args else exc})") from None
    layout = [entry[0] for entry in container.Root.layout()]
    index = {id(b): i for i, b in enumerate(layout)}
    parent = [-1] * len(layout)
    for b in layout:
        for c in b.Children:
            parent[index[id(c)]] = index[id(b)]
    n = len(layout)
    offsets = np.array([[b.Offset.x, b.Offset.y, b.Offset.z] for b in layout], dtype=np.float64) * scale
    quat = np.array([[[k.Rotation.x, k.Rotation.y, k.Rotation.z, k.Rotation.w] for k in b.Keyframes]
                     for b in layout], dtype=np.float64)  # fmt: skip
    local = Rotation.from_quat(quat.reshape(-1, 4)).as_matrix().reshape(n, frames, 3, 3)
    world = np.empty_like(local)
    for i in range(n):
        world[i] = local[i] if parent[i] < 0 else world[parent[i]] @ local[i]
    root_pos = np.array([[k.Position.x, k.Position.y, k.Position.z] for k in layout[0].Keyframes]) * scale
    return layout, parent, offsets, world, root_pos, float(container.FrameTime)


def smpl_joint_names(names: Sequence[str], extra: dict[str, str] | None = None) -> list[str | None]:
    """The SMPL joint of each of a skeleton's joints (file order; None: none, or taken by an earlier
    joint): ``extra`` first, then :func:`smpl_joint_name`. In the Biovision naming (``LeftCollar``,
    ``LeftShoulder``, ``LeftElbow``, ``LeftWrist``) ``LeftShoulder`` is the upper arm, where Mixamo and
    CMU (``LeftShoulder``, ``LeftArm``, ...) call the clavicle so: a ``*shoulder`` joint whose collar
    is already taken becomes the shoulder (upper arm) when that is free."""
    extra = extra or {}
    out: list[str | None] = []
    taken: set[str] = set()
    for raw in names:
        name = extra.get(raw) or smpl_joint_name(raw)
        if name in taken and name.endswith("_collar") and "shoulder" in raw.lower():
            name = name.replace("_collar", "_shoulder")
        if name not in JOINT_INDEX or name in taken:
            name = None
        else:
            taken.add(name)
        out.append(name)
    return out


def bvh_joint_positions(
    path: str | os.PathLike[str], up: str = "y", scale: float = 1.0
) -> tuple[list[str], np.ndarray, float]:
    """The BVH's joint names (file order), their (T, n, 3) world positions in the Z-up world (lengths x
    ``scale``) and the frame rate: the capture as it is, with no retargeting."""
    p = Path(path)
    layout, parent, offsets, world, root_pos, frame_time = _read_source(p, scale)
    pos = _joint_world_positions(world, offsets, parent, root_pos)  # (n, T, 3), file frame
    return [b.Name for b in layout], np.swapaxes(pos, 0, 1) @ _to_world_up(up).T, 1.0 / frame_time


def read_bvh(
    path: str | os.PathLike[str],
    rest: np.ndarray | None = None,
    up: str = "y",
    scale: float = 1.0,
    names: dict[str, str] | None = None,
    shape: np.ndarray | None = None,
    body_model: str = "free",
) -> tuple[Motion, np.ndarray]:
    """Read a BVH into a Motion on the SMPL tree; also return the rest skeleton it is posed on.

    Args:
        rest: (24, 3) target rest skeleton (SMPL canonical frame); default the file's own joints.
        up: the file's up axis, ``y`` (usual) or ``z``.
        scale: multiplies the file's lengths to get metres (0.01 for centimetres).
        names: extra BVH-name -> SMPL-name mapping, consulted before the built-in one.
    """
    p = Path(path)
    layout, parent, offsets, world, root_pos, frame_time = _read_source(p, scale)
    frames = world.shape[1]
    w = _to_world_up(up)
    n = len(layout)
    rest_src = np.zeros((n, 3))
    for i in range(n):
        rest_src[i] = offsets[i] + (rest_src[parent[i]] if parent[i] >= 0 else 0.0)

    # SMPL joint -> BVH joint
    mapped = smpl_joint_names([b.Name for b in layout], names)
    smpl_of = {JOINT_INDEX[name]: i for i, name in enumerate(mapped) if name is not None}
    for req in ("pelvis",):
        if JOINT_INDEX[req] not in smpl_of:
            raise MoconError(
                f"{p}: no joint maps to SMPL '{req}' (names: {', '.join(b.Name for b in layout)})"
            )
    _fill_spine(parent, smpl_of)

    # body frame: turn about Y so that the left hip lies towards +X
    body = np.eye(3)
    lh, rh = smpl_of.get(JOINT_INDEX["left_hip"]), smpl_of.get(JOINT_INDEX["right_hip"])
    if lh is not None and rh is not None:
        d = rest_src[lh] - rest_src[rh]
        if np.hypot(d[0], d[2]) > 1e-9:
            yaw = math.atan2(-d[2], d[0])  # angle about +Y that takes +X onto d's horizontal direction
            body = Rotation.from_rotvec([0.0, yaw, 0.0]).as_matrix()
    src_points = np.full((NUM_JOINTS, 3), np.nan)
    seg = np.full((frames, NUM_JOINTS, 3, 3), np.nan)
    seg_id = np.full(NUM_JOINTS, -1)
    for j, i in smpl_of.items():
        seg_id[j] = i
        src_points[j] = body.T @ (rest_src[i] - rest_src[smpl_of[0]])
        seg[:, j] = w @ world[i] @ body
    target = _default_rest(src_points) if rest is None else np.asarray(rest, dtype=np.float64)
    if target.shape != (NUM_JOINTS, 3):
        raise MoconError(f"rest skeleton must be ({NUM_JOINTS}, 3), got {target.shape}")
    pelvis = smpl_of[0]
    pelvis_file = (
        root_pos if pelvis == 0 else _joint_world_positions(world, offsets, parent, root_pos)[pelvis]
    )
    root_world = pelvis_file @ w.T
    poses, trans = retarget(seg, src_points, root_world, target, seg_id)
    motion = Motion(
        poses=poses,
        trans=trans,
        shape=np.zeros(10) if shape is None else shape,
        fps=1.0 / frame_time,
        body_model=body_model,
        source=str(p),
    )
    return motion, target


def _joint_world_positions(world: np.ndarray, offsets: np.ndarray, parent: list[int], root_pos: np.ndarray):
    """(n, T, 3) world positions of all BVH joints (file frame)."""
    n = len(parent)
    pos = np.empty((n, root_pos.shape[0], 3))
    for i in range(n):
        if parent[i] < 0:
            pos[i] = root_pos
        else:
            pos[i] = pos[parent[i]] + world[parent[i]] @ offsets[i]
    return pos


def _fill_spine(parent: list[int], smpl_of: dict[int, int]) -> None:
    """Map the joints strictly between the pelvis and the neck (or collars) onto spine1..3."""
    stop = smpl_of.get(JOINT_INDEX["neck"])
    if stop is None:
        return
    chain = []
    i = parent[stop]
    while i >= 0 and i != smpl_of[0]:
        chain.append(i)
        i = parent[i]
    chain.reverse()
    if not chain:
        return
    # bottom joint -> spine1, top joint -> spine3, one in between -> spine2
    picks = {"spine1": chain[0], "spine3": chain[-1]}
    if len(chain) >= 3:
        picks["spine2"] = chain[len(chain) // 2]
    elif len(chain) == 1:
        picks = {"spine3": chain[0]}
    for name, i in picks.items():
        smpl_of[JOINT_INDEX[name]] = i


def _default_rest(src_points: np.ndarray) -> np.ndarray:
    """The file's own skeleton as SMPL rest joints; joints it lacks sit on their parent."""
    rest = np.zeros((NUM_JOINTS, 3))
    for j in range(NUM_JOINTS):
        if np.isfinite(src_points[j]).all():
            rest[j] = src_points[j]
        elif j:
            rest[j] = rest[PARENTS[j]]
    return rest
