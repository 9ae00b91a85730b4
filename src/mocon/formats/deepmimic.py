"""The DeepMimic reference clips that ship in the ``pybullet`` wheel, retargeted onto the SMPL tree.

Source format (``pybullet_data/data/motions/humanoid3d_*.txt``): JSON ``{"Loop": "wrap"|"none",
"Frames": [[...44 numbers...], ...]}``. Each row (verified against
``pybullet_envs/deep_mimic/env/humanoid_pose_interpolator.py`` and ``humanoid_stable_pd.py``) is

    duration | root position (3) | root quat (4, w x y z) | chest (4) | neck (4) | right hip (4) |
    right knee (1) | right ankle (4) | right shoulder (4) | right elbow (1) | left hip (4) |
    left knee (1) | left ankle (4) | left shoulder (4) | left elbow (1)

``duration`` is the time to the next row (0 on the last). Quaternions are local rotations of each link
relative to its parent link, wxyz; knees and elbows are revolute about the link's +Z.

The skeleton is ``pybullet_data/humanoid/humanoid.urdf`` loaded with ``globalScaling=0.25`` (metres).
Its world is Y-up; its body frame is +X forward, +Y up, +Z the person's right; all link frames are
aligned with the root frame in the zero pose, which stands with legs and **arms straight down**.
Knee flexion is a negative angle, elbow flexion positive.

Conversion (see :mod:`mocon.formats.retarget` for the general rule):

* World: ``W = R_x(+90 deg)`` (Y-up to Z-up; DeepMimic's +X stays +X, ground y=0 becomes z=0).
* Body frame: ``B = R_y(+90 deg)`` maps SMPL's canonical axes onto DeepMimic's (SMPL +Z forward ->
  DM +X, SMPL +X left -> DM -Z, +Y up -> +Y), so a link's world rotation ``Q`` becomes ``W Q B``.
* Root: SMPL ``pelvis`` = DeepMimic root joint; ``trans = W root_position - rest[0]``.
* Chest: DeepMimic's single chest joint sits at SMPL ``spine3``; ``spine1`` and ``spine2`` lie on the
  root-to-chest segment and stay rigid with the pelvis (local identity), so the whole chest rotation is
  carried by ``spine3``. This keeps every joint where DeepMimic puts it (a bend spread over three SMPL
  pivots would not). Collars are rigid with ``spine3`` (DeepMimic has none).
* Neck: DeepMimic's neck rotation goes to SMPL ``neck``; ``head`` is rigid with it (local identity).
* Knees and elbows: the 1-DoF angle about DM's +Z (the person's right) becomes a rotation about
  SMPL's ``B^T e_z = -X`` for knees, ``R_x(-angle)``, i.e. flexion positive about +X as in SMPL;
  for elbows the T-pose rest offset ``A = R_z(-+90 deg)`` turns the axis into SMPL's forearm hinge,
  ``-Y`` (left) / ``+Y`` (right): flexion swings the forearm forward (+Z) in the T-pose frame.
* Arms: SMPL's zero pose is a T-pose. Shoulders, elbows, wrists and hands carry the rest offset
  ``A = R_z(-90 deg)`` (left arm, +X onto down) / ``R_z(+90 deg)`` (right); so the DeepMimic zero pose
  imports as SMPL shoulders rotated arms-down and every arm joint lands where DeepMimic's does.
* Wrists (fixed in DeepMimic), feet and hands follow their parent (local identity).
* Ankles are matched by the ankle-to-toe bone like every other joint. DeepMimic has no toe: its toe
  base (:func:`source_rest_points`) is put ``TOE_FORWARD`` in front of the ankle at the target skeleton's
  own rest angle below the horizontal (:func:`target_toe_drop`; FreeBody 19.4 deg), so the retargeted
  foot keeps the clip's orientation (the clip's midstance feet are level within 2 deg, as a real
  person's are). A fixed guess of 27 deg (``TOE_DROP`` below the ankle, still used without a target)
  turned every foot 7.2 deg toe-down on FreeBody: the retargeted walk stood 4-10 deg toe-down on its
  front edges, the character's stance grounding lifted the clip 12-26 mm to put those edges on the
  floor, and a flat-footed physical foot was 3 cm off the truth's foot height.

Retargeting is exact (to float precision) for :func:`rest_joints` (DeepMimic's bone lengths and
directions with SMPL's T-pose arms); with another rest skeleton (a body model's) the rotations are
the same bone-direction match and joint positions differ only by the skeletons' rigid shapes: with
FreeBody's mean T-pose directions and DeepMimic's lengths (:func:`smpl_direction_rest`) that is a
constant 27 mm mean over the matched joints (12 mm hips/legs, 46 mm arms, 57 mm neck), whatever the clip.
Onto a body model's own proportions (``load_deepmimic(body=...)``) the bone-direction match moves the
feet (FreeBody's hips are 23 mm wider each side, its legs 5 % shorter: ankles 50-80 mm off the clip's,
the walk's CoM outside the stance foot); there the foot-preserving retarget (:func:`retarget_frames`
with ``preserve_feet``) scales the clip by the leg-length ratio and solves the legs analytically
(:mod:`mocon.formats.leg_ik`) so the ankles land where the scaled clip puts them.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from mocon.body.skeleton import JOINT_INDEX, NUM_JOINTS, PARENTS
from mocon.errors import MoconError
from mocon.formats.leg_ik import KNEE_AXIS, LEGS, solve_leg_ik
from mocon.formats.retarget import Y_UP_TO_Z_UP, resample_times, rest_offsets, retarget
from mocon.motion import Motion

URDF_SCALE = 0.25  # humanoid_stable_pd.py loads humanoid.urdf with globalScaling=0.25
ROW_LENGTH = 44

# Links of humanoid.urdf in pybullet's link order (URDF_MAINTAIN_LINK_ORDER): index == pybullet link
# index; link 0 ("root") is welded to the base, whose pose is the clip's root pose.
DM_LINKS: tuple[str, ...] = (
    "root", "chest", "neck",
    "right_hip", "right_knee", "right_ankle", "right_shoulder", "right_elbow", "right_wrist",
    "left_hip", "left_knee", "left_ankle", "left_shoulder", "left_elbow", "left_wrist",
)  # fmt: skip
DM_PARENTS: tuple[int, ...] = (-1, 0, 1, 0, 3, 4, 1, 6, 7, 0, 9, 10, 1, 12, 13)
# Joint origins in the parent link frame, URDF units (x forward, y up, z right).
_DM_OFFSETS_URDF = np.array([
    [0.0, 0.0, 0.0],
    [0.0, 0.944604, 0.0],
    [0.0, 0.895576, 0.0],
    [0.0, 0.0, 0.339548],
    [0.0, -1.686184, 0.0],
    [0.0, -1.639480, 0.0],
    [-0.0962, 0.974, 0.73244],
    [0.0, -1.099152, 0.0],
    [0.0, -1.035788, 0.0],
    [0.0, 0.0, -0.339548],
    [0.0, -1.686184, 0.0],
    [0.0, -1.639480, 0.0],
    [-0.0962, 0.974, -0.73244],
    [0.0, -1.099152, 0.0],
    [0.0, -1.035788, 0.0],
])  # fmt: skip
DM_OFFSETS = _DM_OFFSETS_URDF * URDF_SCALE  # metres
# Columns of each link's local rotation in a frame row: (start, 4) quaternion wxyz or (start, 1) angle.
_ROW_SLOTS: dict[int, tuple[int, int]] = {
    1: (8, 4), 2: (12, 4),
    3: (16, 4), 4: (20, 1), 5: (21, 4), 6: (25, 4), 7: (29, 1),
    9: (30, 4), 10: (34, 1), 11: (35, 4), 12: (39, 4), 13: (43, 1),
}  # fmt: skip

# Body frame change: p_dm = B p_smpl, B = R_y(+90 deg).
B_SMPL_TO_DM = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])

# The DeepMimic link that carries each SMPL joint's segment.
SEGMENT_LINK: dict[str, str] = {
    "pelvis": "root", "spine1": "root", "spine2": "root", "spine3": "chest",
    "left_collar": "chest", "right_collar": "chest", "neck": "neck", "head": "neck",
    "left_hip": "left_hip", "left_knee": "left_knee", "left_ankle": "left_ankle", "left_foot": "left_ankle",
    "right_hip": "right_hip", "right_knee": "right_knee", "right_ankle": "right_ankle",
    "right_foot": "right_ankle",
    "left_shoulder": "left_shoulder", "left_elbow": "left_elbow", "left_wrist": "left_wrist",
    "left_hand": "left_wrist",
    "right_shoulder": "right_shoulder", "right_elbow": "right_elbow", "right_wrist": "right_wrist",
    "right_hand": "right_wrist",
}  # fmt: skip
_SEGMENT = np.array([DM_LINKS.index(SEGMENT_LINK[n]) for n in JOINT_INDEX])

# SMPL joints that coincide with DeepMimic joints (used to measure retargeting error).
MATCHED_JOINTS: dict[str, str] = {
    "pelvis": "root", "spine3": "chest", "neck": "neck",
    "left_hip": "left_hip", "left_knee": "left_knee", "left_ankle": "left_ankle",
    "right_hip": "right_hip", "right_knee": "right_knee", "right_ankle": "right_ankle",
    "left_shoulder": "left_shoulder", "left_elbow": "left_elbow", "left_wrist": "left_wrist",
    "right_shoulder": "right_shoulder", "right_elbow": "right_elbow", "right_wrist": "right_wrist",
}  # fmt: skip

HAND_LENGTH = 0.08  # m, wrist to SMPL hand joint (DeepMimic has no hand)
TOE_FORWARD = 0.10  # m, ankle to the SMPL toe base, forward (DeepMimic has no toe)
TOE_DROP = 0.05  # m, ankle to the toe base, down, when no target skeleton gives its angle


def _dm_rest_links() -> np.ndarray:
    """(15, 3) DeepMimic joint positions in its zero pose, DM body frame, metres, root at 0."""
    pos = np.zeros((len(DM_LINKS), 3))
    for i, p in enumerate(DM_PARENTS):
        if p >= 0:
            pos[i] = pos[p] + DM_OFFSETS[i]
    return pos


def _dm_rest_smpl_points(toe_drop: float = TOE_DROP) -> np.ndarray:
    """(24, 3) where each SMPL joint sits on DeepMimic's zero-pose skeleton (DM body frame, metres).

    Joints DeepMimic lacks are placed on its segments: spine1/2 at 1/3 and 2/3 of the root-chest
    segment, collars at shoulder height 35 % of the way out, head 0.10 m above the neck joint (the head
    sphere's centre is 0.175 m up), feet (toe bases) ``TOE_FORWARD`` forward and ``toe_drop`` below the
    ankle, hands :data:`HAND_LENGTH` beyond the wrist along the forearm.
    """
    links = _dm_rest_links()
    li = {n: links[DM_LINKS.index(n)] for n in DM_LINKS}
    pts = np.zeros((NUM_JOINTS, 3))
    for name, link in MATCHED_JOINTS.items():
        pts[JOINT_INDEX[name]] = li[link]
    pts[JOINT_INDEX["spine1"]] = li["chest"] / 3
    pts[JOINT_INDEX["spine2"]] = 2 * li["chest"] / 3
    pts[JOINT_INDEX["head"]] = li["neck"] + [0.0, 0.10, 0.0]
    for side in ("left", "right"):
        sh = li[f"{side}_shoulder"]
        pts[JOINT_INDEX[f"{side}_collar"]] = li["chest"] + [
            sh[0] - li["chest"][0],
            sh[1] - li["chest"][1],
            0.35 * sh[2],
        ]
        pts[JOINT_INDEX[f"{side}_foot"]] = li[f"{side}_ankle"] + [TOE_FORWARD, -toe_drop, 0.0]
        pts[JOINT_INDEX[f"{side}_hand"]] = li[f"{side}_wrist"] + [0.0, -HAND_LENGTH, 0.0]
    return pts


def target_toe_drop(target_rest: np.ndarray) -> float:
    """How far below DeepMimic's ankle (m) its toe base goes, ``TOE_FORWARD`` in front of it, for the
    ankle-to-toe bone to have the angle below the horizontal of ``target_rest``'s (24, 3), SMPL body
    frame, +Y up; the mean over both feet: ``TOE_FORWARD tan(atan2(-v_y, ||v_xz||))``, ``v`` the
    target's ankle-to-foot vector."""
    t = np.asarray(target_rest, dtype=np.float64)
    angles = []
    for side in ("left", "right"):
        v = t[JOINT_INDEX[f"{side}_foot"]] - t[JOINT_INDEX[f"{side}_ankle"]]
        angles.append(np.arctan2(-v[1], np.hypot(v[0], v[2])))
    return TOE_FORWARD * float(np.tan(np.mean(angles)))


def source_rest_points(target_rest: np.ndarray | None = None) -> np.ndarray:
    """(24, 3) DeepMimic's zero pose (arms down) as SMPL joints, SMPL body frame, pelvis at the origin;
    the toe bases at ``target_rest``'s foot angle (:func:`target_toe_drop`), else ``TOE_DROP`` below the
    ankles."""
    drop = TOE_DROP if target_rest is None else target_toe_drop(target_rest)
    return _dm_rest_smpl_points(drop) @ B_SMPL_TO_DM  # rows: B^T p


def rest_joints() -> np.ndarray:
    """(24, 3) the DeepMimic humanoid as an SMPL rest skeleton: its bone lengths, SMPL's T-pose.

    Legs and spine as in DeepMimic's zero pose; each arm chain (shoulder -> elbow -> wrist -> hand)
    swung about the shoulder from straight down to straight out along +X (left) / -X (right).
    """
    rest = source_rest_points()
    for side, sign in (("left", 1.0), ("right", -1.0)):
        sh = rest[JOINT_INDEX[f"{side}_shoulder"]]
        for name in ("elbow", "wrist", "hand"):
            j = JOINT_INDEX[f"{side}_{name}"]
            rest[j] = sh + np.array([sign * np.linalg.norm(rest[j] - sh), 0.0, 0.0])
    return rest


def smpl_direction_rest(directions: np.ndarray) -> np.ndarray:
    """(24, 3) a rest skeleton with the bone directions of ``directions`` and DeepMimic's bone lengths.

    ``directions`` is any SMPL-tree T-pose (e.g. a body model's rest joints); the pelvis stays where it
    is there. Bones with a DeepMimic counterpart take its length (hips, thighs, shins, neck, upper arms,
    forearms). The spine (pelvis -> spine1 -> spine2 -> spine3) and each collar chain (spine3 -> collar
    -> shoulder) stand for one DeepMimic vector (root -> chest, chest -> shoulder): their lengths are the
    non-negative least-squares fit of that vector along the given directions. Feet, head and hands keep
    the lengths of :func:`rest_joints`.
    """
    from scipy.optimize import nnls

    d = np.asarray(directions, dtype=np.float64)
    src = source_rest_points()
    length = {j: float(np.linalg.norm(src[j] - src[PARENTS[j]])) for j in range(1, NUM_JOINTS)}
    unit = {j: (d[j] - d[PARENTS[j]]) / np.linalg.norm(d[j] - d[PARENTS[j]]) for j in range(1, NUM_JOINTS)}
    ji = JOINT_INDEX
    paths = [((ji["spine1"], ji["spine2"], ji["spine3"]), src[ji["spine3"]] - src[ji["pelvis"]])]
    for side in ("left", "right"):
        paths.append(
            ((ji[f"{side}_collar"], ji[f"{side}_shoulder"]), src[ji[f"{side}_shoulder"]] - src[ji["spine3"]])
        )
    for bones, vec in paths:
        fit, _ = nnls(np.stack([unit[b] for b in bones], axis=1), vec)
        length.update(zip(bones, fit, strict=True))
    rest = np.empty((NUM_JOINTS, 3))
    rest[0] = d[0]
    for j in range(1, NUM_JOINTS):
        rest[j] = rest[PARENTS[j]] + length[j] * unit[j]
    return rest


@dataclass
class DeepMimicClip:
    """A clip as stored: ``frames`` (T, 44) rows, ``loop`` flag, file path."""

    name: str
    path: Path
    frames: np.ndarray
    loop: bool

    @property
    def times(self) -> np.ndarray:
        """(T,) time stamp of each row: cumulative durations of the rows before it."""
        return np.concatenate([[0.0], np.cumsum(self.frames[:-1, 0])])


def motions_dir() -> Path:
    try:
        import pybullet_data
    except ImportError:  # pragma: no cover - pybullet is a dependency
        raise MoconError("DeepMimic clips need the 'pybullet' package (pip install pybullet)") from None
    return Path(pybullet_data.getDataPath()) / "data" / "motions"


def clip_names() -> tuple[str, ...]:
    """Short names of the humanoid clips in the pybullet wheel (``walk``, ``run``, ...)."""
    return tuple(sorted(p.stem.removeprefix("humanoid3d_") for p in motions_dir().glob("humanoid3d_*.txt")))


def resolve_clip(name: str | os.PathLike[str]) -> Path:
    """Path of a clip given its short name, ``humanoid3d_<name>``, the file name, or a path to one."""
    p = Path(name)
    if p.suffix == ".txt" and p.is_file():
        return p
    stem = p.name.removesuffix(".txt").removeprefix("humanoid3d_")
    candidate = motions_dir() / f"humanoid3d_{stem}.txt"
    if candidate.is_file():
        return candidate
    raise MoconError(f"unknown DeepMimic clip {str(name)!r}; valid names: {', '.join(clip_names())}")


def is_clip(name: str | os.PathLike[str]) -> bool:
    try:
        resolve_clip(name)
    except MoconError:
        return False
    return True


def read_clip(name: str | os.PathLike[str]) -> DeepMimicClip:
    """Read and check a clip (by name or path). Errors name the file, frame and field."""
    path = resolve_clip(name)
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MoconError(f"{path}: not a readable DeepMimic JSON file ({exc})") from None
    if not isinstance(data, dict) or "Frames" not in data:
        raise MoconError(f"{path}: missing field 'Frames'")
    rows = data["Frames"]
    if not isinstance(rows, list) or len(rows) < 1:
        raise MoconError(f"{path}: field 'Frames' must be a non-empty list of rows")
    for i, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != ROW_LENGTH:
            n = len(row) if isinstance(row, list) else type(row).__name__
            raise MoconError(f"{path}: field 'Frames' frame {i} must have {ROW_LENGTH} numbers, got {n}")
    try:
        frames = np.asarray(rows, dtype=np.float64)
    except (TypeError, ValueError):
        raise MoconError(f"{path}: field 'Frames' holds non-numbers") from None
    bad = ~np.isfinite(frames).all(axis=1)
    if bad.any():
        raise MoconError(f"{path}: field 'Frames' is not finite at frame {int(np.argmax(bad))}")
    if (frames[:-1, 0] <= 0).any():
        i = int(np.argmax(frames[:-1, 0] <= 0))
        raise MoconError(f"{path}: field 'Frames' frame {i} has a non-positive duration {frames[i, 0]}")
    for start, width in [(4, 4), *_ROW_SLOTS.values()]:
        if width == 4:
            norms = np.linalg.norm(frames[:, start : start + 4], axis=1)
            if (norms < 1e-6).any():
                i = int(np.argmax(norms < 1e-6))
                raise MoconError(f"{path}: field 'Frames' frame {i} has a zero quaternion at column {start}")
    loop = str(data.get("Loop", "none")).lower() == "wrap"
    return DeepMimicClip(path.stem.removeprefix("humanoid3d_"), path, frames, loop)


def _quat_wxyz(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(q[:, [1, 2, 3, 0]])  # scipy normalises


def link_local_rotations(frames: np.ndarray) -> np.ndarray:
    """(T, 15, 3, 3) local rotation of each DeepMimic link (root: the root orientation, Y-up world)."""
    t = frames.shape[0]
    local = np.tile(np.eye(3), (t, len(DM_LINKS), 1, 1))
    local[:, 0] = _quat_wxyz(frames[:, 4:8]).as_matrix()
    for link, (start, width) in _ROW_SLOTS.items():
        if width == 4:
            local[:, link] = _quat_wxyz(frames[:, start : start + 4]).as_matrix()
        else:
            local[:, link] = Rotation.from_rotvec(np.outer(frames[:, start], [0.0, 0.0, 1.0])).as_matrix()
    return local


def clip_forward_kinematics(frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """DeepMimic's own FK: (T, 15, 3) joint positions and (T, 15, 3, 3) link rotations, Y-up world."""
    local = link_local_rotations(frames)
    t = frames.shape[0]
    pos = np.zeros((t, len(DM_LINKS), 3))
    rot = np.zeros_like(local)
    for i, p in enumerate(DM_PARENTS):
        if p < 0:
            pos[:, i] = frames[:, 1:4]
            rot[:, i] = local[:, i]
        else:
            pos[:, i] = pos[:, p] + rot[:, p] @ DM_OFFSETS[i]
            rot[:, i] = rot[:, p] @ local[:, i]
    return pos, rot


def leg_scale(target_rest: np.ndarray) -> float:
    """Target leg length over DeepMimic's: mean over both legs of (thigh + shin), hip to ankle."""
    src, tgt = source_rest_points(), np.asarray(target_rest, dtype=np.float64)

    def leg(r: np.ndarray) -> float:
        return float(np.mean([
            np.linalg.norm(r[k] - r[h]) + np.linalg.norm(r[a] - r[k]) for h, k, a in LEGS.values()
        ]))  # fmt: skip

    return leg(tgt) / leg(src)


def retarget_frames(
    frames: np.ndarray, target_rest: np.ndarray | None = None, preserve_feet: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """SMPL poses (T, 24, 3) and trans (T, 3), Z-up world, of DeepMimic rows, one per row.

    With ``preserve_feet`` (foot-preserving retarget, for a target whose proportions differ from
    DeepMimic's, e.g. a body model's rest skeleton): the whole clip is scaled about the world origin by
    ``s = leg_scale(target_rest)`` (root trajectory ``s * root``, so the ground z = 0 and planted feet
    stay put), every joint is first matched by bone direction as usual, then the legs are solved by
    :func:`mocon.formats.leg_ik.solve_leg_ik` so each ankle lands at ``s`` times DeepMimic's own ankle
    position (:func:`clip_forward_kinematics`), i.e. at the source's ankle-to-pelvis offset scaled by
    the leg-length ratio, lateral offset included, whatever the target's hip width; each foot keeps the
    clip's world orientation. The knee hinge axis is DeepMimic's knee axis carried into the target's
    thigh frame (``A_hip^T e_x``, see :mod:`mocon.formats.retarget`). The support geometry (feet under
    the body) is then the clip's, scaled by ``s``.
    """
    target = rest_joints() if target_rest is None else np.asarray(target_rest, dtype=np.float64)
    src = source_rest_points(target_rest)  # no target: DeepMimic's own skeleton, toe at TOE_DROP
    pos, rot = clip_forward_kinematics(frames)
    seg = Y_UP_TO_Z_UP @ rot[:, _SEGMENT] @ B_SMPL_TO_DM  # W Q B for each SMPL joint's link
    root = frames[:, 1:4] @ Y_UP_TO_Z_UP.T
    if not preserve_feet:
        return retarget(seg, src, root, target, _SEGMENT)
    s = leg_scale(target)
    poses, trans = retarget(seg, src, s * root, target, _SEGMENT)
    offsets = rest_offsets(target, src, _SEGMENT)
    ankles = {side: s * pos[:, DM_LINKS.index(f"{side}_ankle")] @ Y_UP_TO_Z_UP.T for side in LEGS}
    axes = {side: offsets[h].T @ KNEE_AXIS for side, (h, _, _) in LEGS.items()}
    poses, _ = solve_leg_ik(poses, trans, target, ankles, axes)
    return poses, trans


def load_deepmimic(
    name: str | os.PathLike[str],
    fps: float | None = None,
    rest: np.ndarray | None = None,
    shape: np.ndarray | None = None,
    body_model: str = "free",
    body: Any = None,
) -> Motion:
    """A DeepMimic clip as a :class:`Motion` on the SMPL tree (Z-up world).

    Args:
        name: clip name (``walk``, ``humanoid3d_walk``, ...) or path to a clip file.
        fps: output frame rate; default the clip's own (1 / its median row duration, snapped to a
            whole number within 0.1 %: the files round durations to 0.03333 s). Rows are placed
            at their own time stamps and resampled (slerp) when ``fps`` is given or durations vary.
        rest: (24, 3) rest skeleton to retarget to (default :func:`rest_joints`); ``trans`` is relative
            to its pelvis. Bone directions only (the feet land where the target's proportions put them).
        shape, body_model: stored in the Motion (default zeros(10), ``free``).
        body: a body model (duck-typed: ``rest_joints(shape tensor)``, ``model_id``, ``num_betas``).
            When given, the clip is retargeted onto its rest skeleton for ``shape`` (default zeros) with
            the foot-preserving retarget (:func:`retarget_frames` with ``preserve_feet``): the clip
            scaled by the leg-length ratio, ankles where the scaled clip puts them, feet oriented as in
            the clip; ``body_model`` becomes ``body.model_id``. Not together with ``rest``.
    """
    feet = body is not None
    if feet:
        import torch

        if rest is not None:
            raise MoconError("load_deepmimic: give either rest or body, not both")
        shape = np.zeros(int(body.num_betas)) if shape is None else np.asarray(shape, dtype=np.float64)
        with torch.no_grad():
            rest = np.asarray(body.rest_joints(torch.as_tensor(shape, dtype=torch.float64)), dtype=np.float64)
        body_model = str(body.model_id)
    clip = read_clip(name)
    poses, trans = retarget_frames(clip.frames, rest, preserve_feet=feet)
    dur = clip.frames[:-1, 0] if clip.frames.shape[0] > 1 else np.array([1.0 / 30.0])
    own_fps = 1.0 / float(np.median(dur))
    if abs(own_fps - round(own_fps)) < 1e-3 * own_fps:  # durations are rounded (0.03333 s): 30 fps
        own_fps = float(round(own_fps))
    uniform = np.allclose(dur, 1.0 / own_fps, rtol=1e-3, atol=1e-6)
    out_fps = own_fps if fps is None else float(fps)
    if fps is not None and not (np.isfinite(out_fps) and out_fps > 0):
        raise MoconError(f"fps must be a positive number, got {fps}")
    if clip.frames.shape[0] > 1 and (fps is not None or not uniform):
        poses, trans = resample_times(poses, trans, clip.times, out_fps)
    return Motion(
        poses=poses,
        trans=trans,
        shape=np.zeros(10) if shape is None else shape,
        fps=out_fps,
        body_model=body_model,
        source=str(clip.path),
    )
