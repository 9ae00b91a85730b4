"""GPA, Geometric Pose Affordance (Wang et al., ICCV 2019): the paper tests on sequences 0, 34, 52.

Layout read (the release's annotation files, as used by the Neural MoCon authors' own GPA scripts and
by PosePile's ``posepile/ds/gpa``)::

    ROOT/xyz_gpa12_cntind_world_cams.json      {"images": [...], "annotations": [...]} (parallel lists)
    ROOT/sequence_ids/group_5view_new_0to5.npy  (S, F, 5): per sequence, per frame, the image id seen
                                                by each of the 5 cameras (0: none)
    ROOT/scene_meshes/img_scene_id.npy          (N,): scene id of each image (optional)
    ROOT/scene_meshes/<mesh whose name ends in the scene id>.obj|.ply|.stl  (optional)

Each ``images[i]`` has ``file_name`` (".../0000000146.png": the zero-padded 10-digit image id) and each
``annotations[i]`` has ``joint_world_mm`` (34, 3) joints in mm in the capture's world, ``joint_imgs_uncrop``
(34, 2) pixels in the 1920 x 1080 frame, and the camera: ``src_cam0`` K (3x3), ``src_cam1`` distortion
(5), ``src_cam2`` rotation (Rodrigues vector), ``src_cam3`` translation in cm. World->camera is OpenCV's
``x_cam = R X + t`` with R from ``src_cam2`` and ``t = 10 src_cam3`` mm, as the Neural MoCon authors
build GPA's extrinsics (one public conversion script instead uses R^T; the loader follows the
authors). Distortion is not applied.

The 34 joints (PosePile's names): pelvis, spine x4, neck, head, head top, right clavicle, shoulder,
elbow, wrist, hand, finger, thumb x2, the same on the left, right hip, knee, ankle, foot, toe, the same
on the left (ankles are 26 and 31).

Not in the files, hence parameters: the frame rate (``fps``, default 30) and the world's up axis
(``up="auto"`` finds the axis along which the head lies above the ankles and rotates it onto +Z; the
scene mesh is assumed to be in the joints' frame and units, and ``Sequence.scene_to_world`` carries the
same rotation and the mm -> m scale).
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from collections.abc import Sequence as Seq
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from mocon.errors import MoconError
from mocon.eval.datasets.common import (
    MM,
    Sequence,
    as_path,
    camera_in_new_world,
    coco_map,
    load_json,
    require_dir,
    require_file,
    similarity4,
    smpl_map,
    to_coco17,
    world_to_z_up,
)

TEST_SEQUENCES = (0, 34, 52)
DEFAULT_FPS = 30.0
IMAGE_SIZE = (1920, 1080)
ANNOTATIONS = "xyz_gpa12_cntind_world_cams.json"
GROUPS = Path("sequence_ids") / "group_5view_new_0to5.npy"
SCENE_IDS = Path("scene_meshes") / "img_scene_id.npy"
MESH_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".glb")

JOINT_NAMES: tuple[str, ...] = (
    "pelvis", "spine", "spine1", "spine2", "spine3", "neck", "head", "head_top",
    "right_clavicle", "right_shoulder", "right_elbow", "right_wrist", "right_hand", "right_finger",
    "right_thumb", "right_thumb2",
    "left_clavicle", "left_shoulder", "left_elbow", "left_wrist", "left_hand", "left_finger",
    "left_thumb", "left_thumb2",
    "right_hip", "right_knee", "right_ankle", "right_foot", "right_toe",
    "left_hip", "left_knee", "left_ankle", "left_foot", "left_toe",
)  # fmt: skip
_SMPL = {
    "pelvis": "pelvis",
    "neck": "neck",
    **{f"{s}_{p}": f"{s}_{p}" for s in ("left", "right") for p in ("hip", "knee", "ankle", "foot")},
    **{f"{s}_{p}": f"{s}_{p}" for s in ("left", "right") for p in ("shoulder", "elbow", "wrist")},
}
_COCO = {
    f"{s}_{p}": f"{s}_{p}"
    for s in ("left", "right")
    for p in ("shoulder", "elbow", "wrist", "hip", "knee", "ankle")
}
TO_SMPL = smpl_map(JOINT_NAMES, _SMPL)
TO_COCO = coco_map(JOINT_NAMES, _COCO)
HEAD = (JOINT_NAMES.index("head"),)
FEET = (JOINT_NAMES.index("left_ankle"), JOINT_NAMES.index("right_ankle"))


def _image_key(file_name: str) -> int | None:
    m = re.search(r"(\d+)\D*$", Path(str(file_name).replace("\\", "/")).stem)
    return int(m.group(1)) if m else None


def _scene_mesh(root: Path, scene_id: int) -> Path | None:
    folder = root / "scene_meshes"
    if not folder.is_dir():
        return None
    for p in sorted(folder.iterdir()):
        if p.suffix.lower() in MESH_SUFFIXES:
            m = re.search(r"(\d+)$", p.stem)
            if m and int(m.group(1)) == scene_id:
                return p
    return None


def load_gpa(
    root: str | os.PathLike[str],
    sequences: Seq[int] = TEST_SEQUENCES,
    view: int = 0,
    fps: float = DEFAULT_FPS,
    up: str = "auto",
) -> Iterator[Sequence]:
    """Yield GPA sequences (by index into ``group_5view_new_0to5.npy``) as seen by camera ``view``."""
    root = as_path(root)
    require_dir(root, "the GPA dataset folder")
    if not 0 <= view < 5:
        raise MoconError(f"GPA view must be 0..4 (five cameras), got {view}")
    groups_path = require_file(root / GROUPS, "GPA's sequence_ids/group_5view_new_0to5.npy")
    try:
        groups = np.load(groups_path, allow_pickle=True)
    except (OSError, ValueError) as exc:
        raise MoconError(f"{groups_path}: not a readable npy file ({exc})") from None
    ann_path = root / ANNOTATIONS
    data = load_json(ann_path, f"GPA's {ANNOTATIONS}")
    if not isinstance(data, dict) or "images" not in data or "annotations" not in data:
        raise MoconError(f"{ann_path}: expected an object with 'images' and 'annotations' lists")
    images, anns = data["images"], data["annotations"]
    if len(images) != len(anns):
        raise MoconError(f"{ann_path}: {len(images)} images but {len(anns)} annotations")
    by_id = {}
    for i, img in enumerate(images):
        key = _image_key(img.get("file_name", "")) if isinstance(img, dict) else None
        if key is not None:
            by_id[key] = i
    scene_ids = np.load(root / SCENE_IDS) if (root / SCENE_IDS).is_file() else None
    for s in sequences:
        if not 0 <= int(s) < len(groups):
            raise MoconError(f"{groups_path}: no sequence {s} (it holds {len(groups)})")
    return _iter_gpa(root, groups, anns, by_id, scene_ids, sequences, view, fps, up, ann_path)


def _iter_gpa(
    root: Path,
    groups: np.ndarray,
    anns: list,
    by_id: dict[int, int],
    scene_ids: np.ndarray | None,
    sequences: Seq[int],
    view: int,
    fps: float,
    up: str,
    ann_path: Path,
) -> Iterator[Sequence]:
    for s in sequences:
        frames = [int(f[view]) for f in np.asarray(groups[int(s)]).reshape(-1, 5) if int(f[view]) != 0]
        idx = [by_id[f] for f in frames if f in by_id]
        if not idx:
            raise MoconError(f"{ann_path}: sequence {s} camera {view} has no annotated image")
        src = f"{ann_path}:sequence {s}"
        try:
            world_mm = np.array([anns[i]["joint_world_mm"] for i in idx], dtype=np.float64)
            uv = np.array([anns[i]["joint_imgs_uncrop"] for i in idx], dtype=np.float64)
            a0 = anns[idx[0]]
            K = np.asarray(a0["src_cam0"], dtype=np.float64).reshape(3, 3)
            R = Rotation.from_rotvec(np.asarray(a0["src_cam2"], dtype=np.float64).reshape(3)).as_matrix()
            t_mm = 10.0 * np.asarray(a0["src_cam3"], dtype=np.float64).reshape(3)
        except (KeyError, TypeError, ValueError) as exc:
            raise MoconError(f"{src}: malformed annotation ({exc!r})") from None
        if world_mm.shape[1:] != (34, 3) or uv.shape[1:] != (34, 2):
            raise MoconError(f"{src}: joint_world_mm must be (34, 3) and joint_imgs_uncrop (34, 2) per frame")
        joints, a, _ = world_to_z_up(world_mm / MM, up, HEAD, FEET)
        camera = camera_in_new_world(K, R, t_mm, a, 1.0 / MM, *IMAGE_SIZE)
        mesh = None
        if scene_ids is not None and idx[0] < len(scene_ids):
            mesh = _scene_mesh(root, int(scene_ids[idx[0]]))
        yield Sequence(
            name=f"gpa/{int(s):04d}/camera{view:02d}",
            fps=fps,
            joints=joints,
            joint_names=JOINT_NAMES,
            to_smpl=TO_SMPL,
            to_coco=TO_COCO,
            dataset="gpa",
            keypoints=to_coco17(uv, TO_COCO),
            camera=camera,
            scene_mesh=mesh,
            scene_to_world=similarity4(a, 1.0 / MM) if mesh is not None else None,
            source=src,
        )
