"""3DOH50K (Zhang, Huang and Wang, "Object-Occluded Human Shape and Pose Estimation from a Single
Color Image", CVPR 2020): the paper tests on sequences 13, 27 and 29.

Layout read (the release's ``testset.zip`` / ``trainset.zip``, as read by PosePile's
``posepile/ds/tdoh`` and by the SPIN-style ``oh3d`` extractor of the same group)::

    ROOT/testset/annots.json     {image_id: annotation}
    ROOT/testset/images/...      the frames

Each annotation holds ``extri`` (4x4 world->camera, translation in metres), ``intri`` (3x3),
``img_path``, ``bbox`` (2x2), SMPL ``betas`` (1, 10), ``pose`` (1, 72) and ``trans`` (1, 3) in the world
frame, ``scale`` (1,), ``smpl_joints_2d`` (24, 2), ``smpl_joints_3d`` (24, 3), ``lsp_joints_2d`` (14, 2),
``lsp_joints_3d`` (14, 3) and ``mask_path``. The 3D joints are camera coordinates in a unit 7 times
smaller than the metre (PosePile converts them to mm with ``* 1000 / 7``): this loader divides them by
:data:`UNITS_PER_METRE` and maps them to the world with ``X = R^T (x_cam - t)``. LSP-14 order:
right ankle, knee, hip, left hip, knee, ankle, right wrist, elbow, shoulder, left shoulder, elbow,
wrist, neck, head top.

Sequences: an ``img_path`` of the per-sequence form ``images/<seq>/Camera<cc>/<frame>.jpg`` (the form
the authors' group uses for its sequence releases) gives the sequence and camera; frames are ordered by
their number. A flat ``img_path`` (``images/<id>.jpg``) carries no sequence, so only ``sequences=None``
(``sequences='all'``: the whole split as one clip, ordered by image id) can be loaded from it.

Not in the files, hence parameters: the frame rate (``fps``, default 30) and the world's up axis
(``up="auto"``: the axis along which the SMPL head lies above the ankles is rotated onto +Z). The image
size is the annotation's ``h_w`` when present, else twice the principal point. The ground-truth
``Motion`` (SMPL ``pose``, ``trans``, first frame's ``betas``) is carried into the Z-up world assuming
``trans`` is in metres in the ``extri`` world (the root turns with the up rotation, ``trans`` so that the
pelvis lands on the converted ``smpl_joints_3d`` pelvis); the file's ``scale`` field is not used.
"""

from __future__ import annotations

import os
import re
from collections import defaultdict
from collections.abc import Iterator
from collections.abc import Sequence as Seq

import numpy as np
from scipy.spatial.transform import Rotation

from mocon.body.skeleton import JOINT_NAMES as SMPL_NAMES
from mocon.errors import MoconError
from mocon.eval.datasets.common import (
    Sequence,
    as_path,
    camera_in_new_world,
    coco_map,
    load_json,
    require_dir,
    to_coco17,
    world_to_z_up,
)
from mocon.motion import Motion

TEST_SEQUENCES = (13, 27, 29)
DEFAULT_FPS = 30.0
UNITS_PER_METRE = 7.0
LSP14_NAMES: tuple[str, ...] = (
    "right_ankle", "right_knee", "right_hip", "left_hip", "left_knee", "left_ankle",
    "right_wrist", "right_elbow", "right_shoulder", "left_shoulder", "left_elbow", "left_wrist",
    "neck", "head_top",
)  # fmt: skip
LSP_TO_COCO = coco_map(LSP14_NAMES, {n: n for n in LSP14_NAMES if n not in ("neck", "head_top")})
HEAD = (15,)
FEET = (7, 8)
_SEQ_PATH = re.compile(r"(?:^|/)(\d+)/(?:camera(\d+)/)?(\d+)\.\w+$", re.IGNORECASE)


def _group(annots: dict, src: str) -> dict[tuple[int, int] | None, list[tuple[int, str]]]:
    """{(sequence, camera) or None (flat layout): [(frame number, image id)]}."""
    groups: dict = defaultdict(list)
    for key, ann in annots.items():
        path = str(ann.get("img_path", "")).replace("\\", "/") if isinstance(ann, dict) else ""
        m = _SEQ_PATH.search(path)
        if m:
            groups[(int(m.group(1)), int(m.group(2) or 0))].append((int(m.group(3)), key))
        else:
            digits = re.sub(r"\D", "", str(key))
            groups[None].append((int(digits) if digits else len(groups[None]), key))
    if not groups:
        raise MoconError(f"{src}: no annotations")
    return groups


def load_oh3d(
    root: str | os.PathLike[str],
    sequences: Seq[int] | str | None = TEST_SEQUENCES,
    split: str = "testset",
    camera: int = 0,
    fps: float = DEFAULT_FPS,
    up: str = "auto",
) -> Iterator[Sequence]:
    """Yield 3DOH50K sequences of ``split`` ("testset" or "trainset") seen by ``camera``.

    ``sequences="all"`` (or None) loads every sequence of the split, or the whole split as one clip
    in the flat layout.
    """
    root = as_path(root)
    require_dir(root, "the 3DOH50K dataset folder (holding testset/annots.json)")
    path = root / split / "annots.json"
    annots = load_json(path, f"3DOH50K's {split}/annots.json")
    if not isinstance(annots, dict):
        raise MoconError(f"{path}: expected an object {{image_id: annotation}}")
    groups = _group(annots, str(path))
    if sequences is None or sequences == "all":
        keys = [k for k in groups if k is None or k[1] == camera]
    else:
        if None in groups and len(groups) == 1:
            raise MoconError(
                f"{path}: img_path has no sequence folders (images/<seq>/Camera<cc>/<frame>.jpg), so "
                f"sequences {list(sequences)} cannot be selected; pass sequences='all' for the whole split"
            )
        keys = []
        for s in sequences:
            if (int(s), camera) not in groups:
                have = sorted({k[0] for k in groups if k is not None})
                raise MoconError(f"{path}: no sequence {s} camera {camera} (sequences present: {have})")
            keys.append((int(s), camera))
    return _iter_oh3d(annots, groups, keys, split, str(path), fps, up)


def _iter_oh3d(
    annots: dict, groups: dict, keys: list, split: str, path: str, fps: float, up: str
) -> Iterator[Sequence]:
    for key in sorted(keys, key=lambda k: (-1, -1) if k is None else k):
        frames = [annots[k] for _, k in sorted(groups[key])]
        name = f"3doh/{split}" if key is None else f"3doh/{key[0]:04d}/camera{key[1]:02d}"
        yield _sequence(frames, name, f"{path}:{name}", fps, up)


def _sequence(frames: list[dict], name: str, src: str, fps: float, up: str) -> Sequence:
    try:
        extri = np.array([f["extri"] for f in frames], dtype=np.float64).reshape(-1, 4, 4)
        cam_j = np.array([f["smpl_joints_3d"] for f in frames], dtype=np.float64) / UNITS_PER_METRE
        lsp2d = np.array([np.asarray(f["lsp_joints_2d"])[:, :2] for f in frames], dtype=np.float64)
        K = np.asarray(frames[0]["intri"], dtype=np.float64).reshape(3, 3)
        poses = np.array([f["pose"] for f in frames], dtype=np.float64).reshape(-1, 24, 3)
        trans = np.array([f["trans"] for f in frames], dtype=np.float64).reshape(-1, 3)
        betas = np.asarray(frames[0]["betas"], dtype=np.float64).reshape(-1)
        hw = frames[0].get("h_w")
    except (KeyError, TypeError, ValueError) as exc:
        raise MoconError(f"{src}: malformed annotation ({exc!r})") from None
    if cam_j.shape[1:] != (24, 3) or lsp2d.shape[1:] != (14, 2):
        raise MoconError(f"{src}: smpl_joints_3d must be (24, 3) and lsp_joints_2d (14, 2) per frame")
    R, t = extri[:, :3, :3], extri[:, :3, 3]
    world = np.einsum("tji,tkj->tki", R, cam_j - t[:, None, :])  # R^T (x - t)
    joints, a, _ = world_to_z_up(world, up, HEAD, FEET)
    if hw is not None:
        height, width = int(hw[0]), int(hw[1])
    else:
        width, height = int(round(2 * K[0, 2])), int(round(2 * K[1, 2]))
    camera = camera_in_new_world(K, R[0], t[0], a, 1.0, width, height)
    # Ground-truth SMPL motion in the new world: the root turns with A; the pelvis p = J0 + trans moves
    # to A p, so trans' = A p - J0 with J0 = p - trans.
    rot = Rotation.from_matrix(a) * Rotation.from_rotvec(poses[:, 0])
    poses[:, 0] = rot.as_rotvec()
    pelvis_old = world[:, 0]
    trans_new = pelvis_old @ a.T - (pelvis_old - trans)
    motion = Motion(poses=poses, trans=trans_new, shape=betas, fps=fps, body_model="smpl", source=src)
    return Sequence(
        name=name,
        fps=fps,
        joints=joints,
        joint_names=SMPL_NAMES,
        to_smpl=tuple(range(24)),
        to_coco=(-1,) * 24,
        dataset="3doh",
        keypoints=to_coco17(lsp2d, LSP_TO_COCO),
        camera=camera,
        motion=motion,
        source=src,
    )
