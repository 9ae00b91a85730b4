"""Human3.6M (Ionescu et al., TPAMI 2014): the paper tests on subjects S9 and S11 at 25 Hz.

Two on-disk layouts are read (``layout="auto"`` picks whichever ``root`` holds):

``original`` -- the release as downloaded from the Human3.6M site::

    ROOT/metadata.xml                                     camera calibration (optional)
    ROOT/S9/MyPoseFeatures/D3_Positions/Walking 1.cdf      variable 'Pose' (1, T, 96): 32 joints x (x, y, z)
    ROOT/S9/MyPoseFeatures/D2_Positions/Walking 1.54138969.cdf   'Pose' (1, T, 64): 32 joints x (u, v)

  3D positions are in millimetres in the capture's world frame, which is Z-up with the floor near
  z = 0; poses are sampled at 50 Hz. 2D positions are pixels of the named camera's video. The CDF
  files are read with ``cdflib`` (``cdflib.CDF(path)['Pose']``, as in VideoPose3D's
  ``data/prepare_data_h36m.py --from-source-cdf``).

``videopose3d`` -- the preprocessed files of VideoPose3D (Pavllo et al. 2019,
  ``data/prepare_data_h36m.py``), widely reused by later work::

    ROOT/data_3d_h36m.npz         'positions_3d': {subject: {action: (T, 32, 3) float32, metres}}
    ROOT/data_2d_h36m_gt.npz      'positions_2d': {subject: {action: [4 x (T, 17, 2) pixels]}},
                                  'metadata': {'num_joints': 17, 'keypoints_symmetry': ..., ['layout_name']}
    ROOT/data_2d_h36m_cpn_ft_h36m_dbb.npz, data_2d_h36m_detectron_pt_coco.npz  (same layout)

  The 3D positions are the CDF's divided by 1000 (same world frame, 50 Hz). The 2D lists hold the four
  cameras in the order 54138969, 55011271, 58860488, 60457274, each with the 17 joints that VideoPose3D
  keeps (32-joint indices 0, 1, 2, 3, 6, 7, 8, 12, 13, 14, 15, 17, 18, 19, 25, 26, 27) unless
  ``metadata['layout_name'] == 'coco'`` (COCO-17 order, as the Detectron detections are).
  VideoPose3D renames actions TakingPhoto -> Photo and WalkingDog -> WalkDog and drops S11 Directions
  (a corrupted video); this loader drops S11 Directions in both layouts for the same reason.

Cameras come from ``metadata.xml``: its ``<w0>[...]</w0>`` vector holds, for subject s (1..11) and
camera c (1..4), the extrinsics at offset ``6 ((c-1) 11 + (s-1))`` (three angles ``a`` in radians,
then the camera centre ``T`` in mm) and the intrinsics at ``264 + 9 (c-1)`` (f (2), c (2), then 5
distortion terms), with ``R = Rx(a0) Ry(a1) Rz(a2)`` and ``x_cam = R (X - T)`` (as read by the
Human3.6M toolbox ports, e.g. EasyMocap's and 3d-pose-baseline's). Lens distortion is not applied
(the Camera record is a pinhole). Image sizes: 1000 x 1002 for 54138969 and 60457274, 1000 x 1000
for the other two.

The 32 joints follow the release's skeleton (the parents VideoPose3D lists); Martinez et al.'s
``H36M_NAMES`` name the 17 that move (Hip, RHip, RKnee, RFoot, LHip, LKnee, LFoot, Spine, Thorax,
Neck/Nose, Head, LShoulder, LElbow, LWrist, RShoulder, RElbow, RWrist).
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from collections.abc import Sequence as Seq
from pathlib import Path

import numpy as np

from mocon.errors import MoconError
from mocon.eval.datasets.common import (
    MM,
    Sequence,
    as_path,
    coco_map,
    load_npz_dict,
    require_dir,
    require_file,
    smpl_map,
    to_coco17,
)
from mocon.kinematic.camera import Camera

NATIVE_FPS = 50.0
TEST_SUBJECTS = ("S9", "S11")
TEST_FPS = 25.0
CAMERA_IDS = ("54138969", "55011271", "58860488", "60457274")
IMAGE_SIZE = {
    "54138969": (1000, 1002),
    "55011271": (1000, 1000),
    "58860488": (1000, 1000),
    "60457274": (1000, 1002),
}
SKIPPED = {("S11", "Directions")}  # corrupted video (VideoPose3D drops it too)

JOINT_NAMES: tuple[str, ...] = (
    "pelvis", "right_hip", "right_knee", "right_ankle", "right_toe_base", "right_toe_end",
    "left_hip", "left_knee", "left_ankle", "left_toe_base", "left_toe_end",
    "spine", "spine1", "thorax", "neck_nose", "head_top",
    "left_clavicle", "left_shoulder", "left_elbow", "left_wrist", "left_thumb", "left_thumb_end",
    "left_hand", "left_hand_end",
    "right_clavicle", "right_shoulder", "right_elbow", "right_wrist", "right_thumb", "right_thumb_end",
    "right_hand", "right_hand_end",
)  # fmt: skip
PARENTS: tuple[int, ...] = (
    -1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 12, 16, 17, 18, 19, 20, 19, 22, 12, 24, 25, 26, 27,
    28, 27, 30,
)  # fmt: skip
KEPT17: tuple[int, ...] = (0, 1, 2, 3, 6, 7, 8, 12, 13, 14, 15, 17, 18, 19, 25, 26, 27)

# Correspondences to the SMPL tree (the joints whose locations agree, up to marker placement) ...
_SMPL = {
    "pelvis": "pelvis",
    "left_hip": "left_hip",
    "right_hip": "right_hip",
    "left_knee": "left_knee",
    "right_knee": "right_knee",
    "left_ankle": "left_ankle",
    "right_ankle": "right_ankle",
    "left_toe_base": "left_foot",
    "right_toe_base": "right_foot",
    "thorax": "neck",
    "left_shoulder": "left_shoulder",
    "right_shoulder": "right_shoulder",
    "left_elbow": "left_elbow",
    "right_elbow": "right_elbow",
    "left_wrist": "left_wrist",
    "right_wrist": "right_wrist",
}
# ... and to COCO-17 (H36M has no eyes or ears; its Neck/Nose joint stands in for the nose).
_COCO = {
    "neck_nose": "nose",
    **{
        f"{s}_{p}": f"{s}_{p}"
        for s in ("left", "right")
        for p in ("shoulder", "elbow", "wrist", "hip", "knee")
    },
    "left_ankle": "left_ankle",
    "right_ankle": "right_ankle",
}
TO_SMPL = smpl_map(JOINT_NAMES, _SMPL)
TO_COCO = coco_map(JOINT_NAMES, _COCO)
TO_COCO_17 = tuple(TO_COCO[i] for i in KEPT17)


# ------------------------------------------------------------------------------------------ cameras
def _rot_xyz(a: np.ndarray) -> np.ndarray:
    x, y, z = a
    rx = np.array([[1, 0, 0], [0, np.cos(x), -np.sin(x)], [0, np.sin(x), np.cos(x)]])
    ry = np.array([[np.cos(y), 0, np.sin(y)], [0, 1, 0], [-np.sin(y), 0, np.cos(y)]])
    rz = np.array([[np.cos(z), -np.sin(z), 0], [np.sin(z), np.cos(z), 0], [0, 0, 1]])
    return rx @ ry @ rz


def read_metadata_cameras(path: Path) -> dict[tuple[str, str], Camera]:
    """{(subject, camera id): Camera in metres} from the release's ``metadata.xml``."""
    require_file(path, "the Human3.6M release's metadata.xml")
    text = path.read_text(errors="replace")
    m = re.search(r"<w0>\s*\[(.*?)\]\s*</w0>", text, re.DOTALL)
    if m is None:
        raise MoconError(f"{path}: no <w0>[...]</w0> camera vector (expected the Human3.6M metadata.xml)")
    try:
        w0 = np.array([float(v) for v in m.group(1).split()])
    except ValueError as exc:
        raise MoconError(f"{path}: malformed <w0> camera vector ({exc})") from None
    if w0.size < 264 + 36:
        raise MoconError(
            f"{path}: <w0> holds {w0.size} numbers, expected at least 300 (11 subjects x 4 cameras)"
        )
    cams: dict[tuple[str, str], Camera] = {}
    for c, cam_id in enumerate(CAMERA_IDS):
        intr = w0[264 + 9 * c : 264 + 9 * c + 9]
        K = np.array([[intr[0], 0.0, intr[2]], [0.0, intr[1], intr[3]], [0.0, 0.0, 1.0]])
        w, h = IMAGE_SIZE[cam_id]
        for s in range(11):
            ext = w0[6 * (c * 11 + s) : 6 * (c * 11 + s) + 6]
            R = _rot_xyz(ext[:3])
            t = -R @ (ext[3:] / MM)
            cams[(f"S{s + 1}", cam_id)] = Camera(K=K, R=R, t=t, width=w, height=h)
    return cams


# ------------------------------------------------------------------------------------------ readers
def read_cdf_pose(path: Path, width: int) -> np.ndarray:
    """A Human3.6M CDF's 'Pose' variable as (T, 32, width)."""
    try:
        import cdflib
    except ImportError:  # pragma: no cover - cdflib is a dependency
        raise MoconError("reading Human3.6M CDF files needs the 'cdflib' package") from None
    require_file(path, "a Human3.6M CDF pose file")
    try:
        pose = np.asarray(cdflib.CDF(os.fspath(path)).varget("Pose"), dtype=np.float64)
    except Exception as exc:  # cdflib raises assorted errors on bad files
        raise MoconError(f"{path}: not a readable CDF file with a 'Pose' variable ({exc})") from None
    if pose.size % (32 * width):
        raise MoconError(f"{path}: 'Pose' has shape {pose.shape}, expected (1, T, {32 * width})")
    return pose.reshape(-1, 32, width)


def _detect_layout(root: Path) -> str:
    if (root / "data_3d_h36m.npz").is_file():
        return "videopose3d"
    if any((root / s / "MyPoseFeatures").is_dir() for s in ("S1", "S5", "S9", "S11")):
        return "original"
    raise MoconError(
        f"{root}: no Human3.6M data found (expected data_3d_h36m.npz (VideoPose3D) or "
        "S9/MyPoseFeatures/D3_Positions/*.cdf (original release))"
    )


def _sequences_3d(root: Path, layout: str, subjects: Seq[str]) -> Iterator[tuple[str, str, np.ndarray, str]]:
    """(subject, action, joints (T, 32, 3) metres, source) in the capture's Z-up world."""
    if layout == "videopose3d":
        path = root / "data_3d_h36m.npz"
        data = load_npz_dict(path, "positions_3d", "VideoPose3D's data_3d_h36m.npz")
        for subject in subjects:
            if subject not in data:
                raise MoconError(f"{path}: no subject '{subject}' in 'positions_3d' (has {sorted(data)})")
            for action in sorted(data[subject]):
                pos = np.asarray(data[subject][action], dtype=np.float64)
                if pos.ndim != 3 or pos.shape[1:] != (32, 3):
                    raise MoconError(f"{path}: {subject}/{action} must be (T, 32, 3), got {pos.shape}")
                yield subject, action, pos, f"{path}:{subject}/{action}"
    else:
        for subject in subjects:
            d3 = require_dir(
                root / subject / "MyPoseFeatures" / "D3_Positions", f"{subject}'s D3_Positions/*.cdf"
            )
            files = sorted(d3.glob("*.cdf"))
            if not files:
                raise MoconError(f"{d3}: no .cdf files (expected e.g. 'Walking 1.cdf')")
            for f in files:
                yield subject, f.stem, read_cdf_pose(f, 3) / MM, str(f)


def _keypoints_2d(
    root: Path, layout: str, kind: str | None, subject: str, action: str, cam_id: str, cache: dict
) -> np.ndarray | None:
    """(T, 17, 3) COCO-17 keypoints of one camera, or None when the files hold none."""
    if kind is None:
        return None
    if layout == "original":
        path = root / subject / "MyPoseFeatures" / "D2_Positions" / f"{action}.{cam_id}.cdf"
        if not path.is_file():
            return None
        return to_coco17(read_cdf_pose(path, 2), TO_COCO)
    path = root / f"data_2d_h36m_{kind}.npz"
    if path not in cache:
        if not path.is_file():
            cache[path] = None
        else:
            pos = load_npz_dict(path, "positions_2d", "VideoPose3D's data_2d_h36m_*.npz")
            with np.load(path, allow_pickle=True) as npz:
                meta = npz["metadata"].item() if "metadata" in npz.files else {}
            cache[path] = (pos, meta)
    if cache[path] is None:
        return None
    pos, meta = cache[path]
    views = pos.get(subject, {}).get(action)
    if views is None:
        return None
    kp = np.asarray(views[CAMERA_IDS.index(cam_id)], dtype=np.float64)
    if kp.ndim != 3 or kp.shape[1] != 17 or kp.shape[2] not in (2, 3):
        raise MoconError(f"{path}: {subject}/{action} camera {cam_id} must be (T, 17, 2), got {kp.shape}")
    conf = kp[..., 2] if kp.shape[2] == 3 else None
    if meta.get("layout_name") == "coco":
        return to_coco17(kp, range(17), conf)
    return to_coco17(kp, TO_COCO_17, conf)


def load_h36m(
    root: str | os.PathLike[str],
    subjects: Seq[str] = TEST_SUBJECTS,
    actions: Seq[str] | None = None,
    cameras: Seq[str] | None = None,
    fps: float | None = TEST_FPS,
    layout: str = "auto",
    keypoints: str | None = "gt",
) -> Iterator[Sequence]:
    """Yield Human3.6M sequences (one per subject, action and camera), resampled to ``fps``.

    ``cameras=None`` means all four when ``metadata.xml`` or 2D keypoints are there, else one
    camera-less sequence per action. ``keypoints`` names the VideoPose3D 2D file
    (``data_2d_h36m_{keypoints}.npz``: "gt", "cpn_ft_h36m_dbb", "detectron_pt_coco"); in the original
    layout any value reads D2_Positions. ``None`` loads no 2D keypoints.
    """
    root = as_path(root)
    require_dir(root, "the Human3.6M dataset folder")
    if layout == "auto":
        layout = _detect_layout(root)
    if layout not in ("original", "videopose3d"):
        raise MoconError(f"Human3.6M layout must be 'auto', 'original' or 'videopose3d', got {layout!r}")
    if cameras is not None:
        unknown = [c for c in cameras if c not in CAMERA_IDS]
        if unknown:
            raise MoconError(f"unknown Human3.6M camera(s) {unknown}; the cameras are {list(CAMERA_IDS)}")
    meta_path = root / "metadata.xml"
    calib = read_metadata_cameras(meta_path) if meta_path.is_file() else {}
    if layout == "videopose3d":
        require_file(root / "data_3d_h36m.npz", "VideoPose3D's data_3d_h36m.npz")
    else:
        for subject in subjects:
            require_dir(root / subject / "MyPoseFeatures" / "D3_Positions", f"{subject}'s D3_Positions/*.cdf")
    return _iter_h36m(root, layout, subjects, actions, cameras, fps, keypoints, calib)


def _iter_h36m(
    root: Path,
    layout: str,
    subjects: Seq[str],
    actions: Seq[str] | None,
    cameras: Seq[str] | None,
    fps: float | None,
    keypoints: str | None,
    calib: dict[tuple[str, str], Camera],
) -> Iterator[Sequence]:
    cache: dict = {}
    wanted = None if actions is None else set(actions)
    for subject, action, joints, source in _sequences_3d(root, layout, subjects):
        if (subject, action) in SKIPPED or (wanted is not None and action not in wanted):
            continue
        views: list[str | None] = list(cameras) if cameras is not None else list(CAMERA_IDS)
        kps = {c: _keypoints_2d(root, layout, keypoints, subject, action, c, cache) for c in views}
        if cameras is None and not calib and all(k is None for k in kps.values()):
            views = [None]
        for cam_id in views:
            kp = kps.get(cam_id) if cam_id is not None else None
            j = joints
            if kp is not None and kp.shape[0] != j.shape[0]:  # detections may run a few frames longer
                n = min(kp.shape[0], j.shape[0])
                j, kp = j[:n], kp[:n]
            name = f"{subject}/{action}" + (f"/{cam_id}" if cam_id else "")
            seq = Sequence(
                name=name,
                fps=NATIVE_FPS,
                joints=j,
                joint_names=JOINT_NAMES,
                to_smpl=TO_SMPL,
                to_coco=TO_COCO,
                dataset="h36m",
                keypoints=kp,
                camera=calib.get((subject, cam_id)) if cam_id else None,
                source=source,
            )
            yield seq.resample(fps) if fps else seq
