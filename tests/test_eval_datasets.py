"""Benchmark loaders, each on a few frames written in the dataset's real on-disk layout."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from mocon.body.kinematics import forward_kinematics
from mocon.body.model import BodyModel, BodyOutput, LinkBoxes
from mocon.body.skeleton import COCO17_NAMES, JOINT_INDEX
from mocon.errors import MoconError
from mocon.eval.datasets import Sequence, load_dataset
from mocon.eval.datasets import gpa as gpa_mod
from mocon.eval.datasets import h36m as h36m_mod
from mocon.eval.datasets import oh3d as oh3d_mod
from mocon.eval.datasets.common import up_rotation
from mocon.eval.metrics import mpjpe

COCO = {n: i for i, n in enumerate(COCO17_NAMES)}


# ------------------------------------------------------------------------------------- Human3.6M
def _h36m_joints_mm(t: int) -> np.ndarray:
    """(T, 32, 3) mm: every joint moves along +x by 10 mm a frame; z (up) grows with the joint index."""
    j = np.arange(32, dtype=np.float64)
    frames = np.arange(t, dtype=np.float64)[:, None]
    return np.stack([100.0 * j + 10.0 * frames, 50.0 * j + 0.0 * frames, 30.0 * j + 5.0 * frames], axis=-1)


def _write_cdf(path: Path, pose: np.ndarray) -> None:
    from cdflib.cdfwrite import CDF

    path.parent.mkdir(parents=True, exist_ok=True)
    data = pose.reshape(1, pose.shape[0], -1).astype(np.float32)
    cdf = CDF(str(path), delete=True)
    spec = {"Variable": "Pose", "Data_Type": CDF.CDF_FLOAT, "Num_Elements": 1, "Rec_Vary": True}
    cdf.write_var({**spec, "Dim_Sizes": list(data.shape[1:])}, var_data=data)
    cdf.close()


H36M_ANGLES = np.array([1.2, -0.3, 0.4])
H36M_CENTRE_MM = np.array([1800.0, -2500.0, 1600.0])


def _write_metadata(path: Path) -> None:
    w0 = np.zeros(300)
    for c in range(4):
        for s in range(11):
            w0[6 * (c * 11 + s) : 6 * (c * 11 + s) + 6] = np.r_[H36M_ANGLES + 0.1 * c, H36M_CENTRE_MM + s]
        w0[264 + 9 * c : 264 + 9 * c + 9] = [1145.0, 1144.0, 512.5, 515.5, 0, 0, 0, 0, 0]
    body = " ".join(f"{v:.6f}" for v in w0)
    path.write_text(f'<?xml version="1.0"?>\n<h36m>\n<w0>[{body}]</w0>\n</h36m>\n')


def _rxyz(a: np.ndarray) -> np.ndarray:
    return Rotation.from_euler("XYZ", a).as_matrix()  # intrinsic X-Y-Z = Rx Ry Rz


@pytest.fixture
def h36m_original(tmp_path: Path) -> Path:
    root = tmp_path / "h36m"
    feats = root / "S9" / "MyPoseFeatures"
    _write_cdf(feats / "D3_Positions" / "Walking 1.cdf", _h36m_joints_mm(10))
    uv = np.stack([np.arange(32.0) * 3 + 100, np.arange(32.0) * 2 + 200], axis=-1)
    _write_cdf(feats / "D2_Positions" / "Walking 1.54138969.cdf", np.tile(uv, (10, 1, 1)))
    _write_cdf(root / "S11" / "MyPoseFeatures" / "D3_Positions" / "Directions.cdf", _h36m_joints_mm(4))
    _write_cdf(root / "S11" / "MyPoseFeatures" / "D3_Positions" / "Eating.cdf", _h36m_joints_mm(6))
    _write_metadata(root / "metadata.xml")
    return root


def test_h36m_original_layout_cdf(h36m_original: Path) -> None:
    seqs = list(load_dataset("h36m", h36m_original))
    names = [s.name for s in seqs]
    assert names[:4] == [f"S9/Walking 1/{c}" for c in h36m_mod.CAMERA_IDS]
    assert not any("Directions" in n for n in names)  # S11 Directions dropped (corrupted video)
    assert [n for n in names if n.startswith("S11")] == [f"S11/Eating/{c}" for c in h36m_mod.CAMERA_IDS]
    seq = seqs[0]
    # 50 Hz -> 25 Hz keeps every other frame; mm -> m; the capture's world is already Z-up.
    assert seq.fps == 25.0 and seq.num_frames == 5
    expected = _h36m_joints_mm(10)[::2] / 1000.0
    np.testing.assert_allclose(seq.joints, expected, atol=1e-5)
    assert seq.joints[0, h36m_mod.JOINT_NAMES.index("head_top"), 2] > seq.joints[0, 0, 2]
    # 2D keypoints (camera 54138969 only): COCO-17, nose from Neck/Nose, no eyes or ears.
    kp = seq.keypoints
    assert kp is not None and kp.shape == (5, 17, 3)
    np.testing.assert_allclose(kp[0, COCO["nose"]], [14 * 3 + 100, 14 * 2 + 200, 1.0])
    np.testing.assert_allclose(kp[0, COCO["left_shoulder"], :2], [17 * 3 + 100, 17 * 2 + 200])
    np.testing.assert_allclose(kp[0, COCO["right_ankle"], :2], [3 * 3 + 100, 3 * 2 + 200])
    assert kp[:, COCO["left_eye"], 2].max() == 0.0
    assert seqs[1].keypoints is None
    # Camera from metadata.xml: R = Rx Ry Rz (angles), x_cam = R (X - T).
    cam = seq.camera
    assert cam is not None and (cam.width, cam.height) == (1000, 1002)
    R = _rxyz(H36M_ANGLES)
    np.testing.assert_allclose(cam.R, R, atol=1e-9)
    x = seq.joints[0, 5]
    xc = R @ (x - (H36M_CENTRE_MM + 8) / 1000.0)  # S9: centre + subject index 8
    np.testing.assert_allclose(cam.to_camera(x), xc, atol=1e-9)
    np.testing.assert_allclose(
        cam.project(x), [1145.0 * xc[0] / xc[2] + 512.5, 1144.0 * xc[1] / xc[2] + 515.5]
    )


def test_h36m_joint_mapping_compares_on_smpl_and_coco(h36m_original: Path) -> None:
    seq = next(iter(load_dataset("h36m", h36m_original, sequences=["S9"], cameras=["54138969"])))
    d, s = seq.smpl_pairs()
    assert s[0] == 0 and d[0] == 0  # pelvis first: root-relative metrics use index 0
    named = {h36m_mod.JOINT_NAMES[i]: int(j) for i, j in zip(d, s, strict=True)}
    assert named["left_toe_base"] == JOINT_INDEX["left_foot"]
    assert named["right_ankle"] == JOINT_INDEX["right_ankle"]
    assert named["left_shoulder"] == JOINT_INDEX["left_shoulder"]  # 32-joint index 17, not the clavicle 16
    pred24 = np.nan_to_num(seq.smpl_joints())
    pred, gt = seq.pair_smpl(pred24)
    assert pred.shape == gt.shape == (5, len(s), 3)
    assert mpjpe(pred, gt) == 0.0
    pred24[:, 0, 0] += 0.01  # the pelvis moves: every root-relative joint is off by 10 mm but the pelvis
    assert mpjpe(*seq.pair_smpl(pred24)) == pytest.approx(10.0 * (len(s) - 1) / len(s))
    dc, c = seq.coco_pairs()
    assert sorted(COCO17_NAMES[i] for i in c) == sorted(
        ["nose"]
        + [
            f"{a}_{b}"
            for a in ("left", "right")
            for b in ("shoulder", "elbow", "wrist", "hip", "knee", "ankle")
        ]
    )


def test_h36m_native_rate_and_camera_less(h36m_original: Path) -> None:
    (h36m_original / "metadata.xml").unlink()
    seqs = list(load_dataset("h36m", h36m_original, sequences=["S9"], fps=None, keypoints=None))
    assert [s.name for s in seqs] == ["S9/Walking 1"]
    assert seqs[0].fps == 50.0 and seqs[0].num_frames == 10 and seqs[0].camera is None


def _write_videopose3d(root: Path) -> None:
    root.mkdir(parents=True)
    pos3d = {
        "S9": {"Walking": (_h36m_joints_mm(9) / 1000).astype(np.float32)},
        "S11": {"Directions": np.zeros((4, 32, 3), np.float32), "Eating": np.ones((6, 32, 3), np.float32)},
    }
    np.savez_compressed(root / "data_3d_h36m.npz", positions_3d=pos3d)
    kp17 = np.stack([np.arange(17.0) + 10 * c for c in range(4)])  # camera c: x = index + 10 c
    pos2d = {
        s: {
            a: [np.tile(np.stack([kp17[c], -kp17[c]], axis=-1), (len(v), 1, 1)) for c in range(4)]
            for a, v in d.items()
        }
        for s, d in pos3d.items()
    }
    pos2d["S9"]["Walking"] = [np.concatenate([p, p[-1:]]) for p in pos2d["S9"]["Walking"]]  # one extra frame
    meta = {"num_joints": 17, "keypoints_symmetry": [[4, 5, 6, 11, 12, 13], [1, 2, 3, 14, 15, 16]]}
    np.savez_compressed(root / "data_2d_h36m_gt.npz", positions_2d=pos2d, metadata=meta)
    coco = {
        "S9": {
            "Walking": [
                np.concatenate([p, np.full((10, 17, 1), 0.5)], axis=-1) for p in pos2d["S9"]["Walking"]
            ]
        }
    }
    meta_coco = {"layout_name": "coco", "num_joints": 17, "keypoints_symmetry": [[1], [2]]}
    np.savez_compressed(root / "data_2d_h36m_detectron_pt_coco.npz", positions_2d=coco, metadata=meta_coco)


def test_h36m_videopose3d_layout(tmp_path: Path) -> None:
    root = tmp_path / "vp3d"
    _write_videopose3d(root)
    seqs = list(load_dataset("Human3.6M", root))
    assert [s.name for s in seqs] == [
        f"{s}/{a}/{c}" for s, a in (("S9", "Walking"), ("S11", "Eating")) for c in h36m_mod.CAMERA_IDS
    ]
    seq = seqs[
        1
    ]  # S9 Walking, camera 55011271; 2D ran one frame longer and was trimmed: 9 frames -> 5 at 25 Hz
    assert seq.num_frames == 5 and seq.camera is None
    np.testing.assert_allclose(seq.joints, _h36m_joints_mm(9)[::2] / 1000, atol=1e-5)
    # 17-joint order (0,1,2,3,6,7,8,12,13,14,15,17,18,19,25,26,27): index 9 is Neck/Nose, 11 LShoulder.
    np.testing.assert_allclose(seq.keypoints[0, COCO["nose"]], [9 + 10, -19, 1.0])
    np.testing.assert_allclose(seq.keypoints[0, COCO["left_shoulder"], :2], [11 + 10, -21])
    np.testing.assert_allclose(seq.keypoints[0, COCO["right_wrist"], :2], [16 + 10, -26])
    det = list(load_dataset("h36m", root, sequences=["S9"], keypoints="detectron_pt_coco"))[0]
    np.testing.assert_allclose(det.keypoints[0, 5], [5, -5, 0.5])  # COCO order kept, confidence read


def test_h36m_missing_files_name_the_path(tmp_path: Path, h36m_original: Path) -> None:
    with pytest.raises(MoconError, match="no such directory"):
        load_dataset("h36m", tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(MoconError, match="data_3d_h36m.npz"):
        load_dataset("h36m", tmp_path / "empty")
    with pytest.raises(MoconError, match="S7"):
        load_dataset("h36m", h36m_original, sequences=["S7"])
    with pytest.raises(MoconError, match="unknown dataset"):
        load_dataset("mpii", h36m_original)


# ------------------------------------------------------------------------------------------- GPA
def _gpa_world_mm(t: int) -> np.ndarray:
    """(T, 34, 3) mm in a Y-up world: the head 1.7 m above the ankles, walking along +x."""
    rng = np.random.default_rng(0)
    base = rng.uniform(-200, 200, size=(34, 3))
    base[:, 1] = rng.uniform(100, 1500, size=34)
    base[gpa_mod.JOINT_NAMES.index("head"), 1] = 1700.0
    for n in ("left_ankle", "right_ankle"):
        base[gpa_mod.JOINT_NAMES.index(n), 1] = 80.0
    return base[None] + np.array([20.0, 0.0, 0.0]) * np.arange(t)[:, None, None]


GPA_RVEC = np.array([0.1, -2.0, 0.05])
GPA_T_CM = np.array([10.0, 120.0, 400.0])


def _write_gpa(root: Path) -> None:
    (root / "sequence_ids").mkdir(parents=True)
    (root / "scene_meshes").mkdir()
    world = _gpa_world_mm(4)
    images, anns = [], []
    for i in range(6):  # image ids 1..6; sequence 1 camera 0 is images 3, 4, 5, 6
        frame = world[max(i - 2, 0)]
        images.append({"file_name": f"Gaussian_img/{i + 1:010d}.png", "image_id": i + 1})
        uv = np.stack([np.arange(34.0) + 100 * i, np.arange(34.0) * 2], axis=-1)
        anns.append(
            {
                "joint_world_mm": frame.tolist(),
                "joint_imgs_uncrop": uv.tolist(),
                "src_cam0": [[1000.0, 0, 960], [0, 1000.0, 540], [0, 0, 1]],
                "src_cam1": [0.0] * 5,
                "src_cam2": GPA_RVEC.tolist(),
                "src_cam3": GPA_T_CM.tolist(),
                "istrains": False,
                "istests": True,
            }
        )
    (root / gpa_mod.ANNOTATIONS).write_text(json.dumps({"images": images, "annotations": anns}))
    groups = np.zeros((2, 4, 5), dtype=np.int64)
    groups[0, :2, 0] = [1, 2]
    groups[1, :, 0] = [3, 4, 5, 6]
    groups[1, :, 1] = [1, 0, 2, 0]
    np.save(root / gpa_mod.GROUPS, groups)
    np.save(root / gpa_mod.SCENE_IDS, np.array([2, 2, 3, 3, 3, 3]))
    (root / "scene_meshes" / "scene_03.obj").write_text("v 0 0 0\nv 1000 0 0\nv 0 0 1000\nf 1 2 3\n")


def test_gpa_layout(tmp_path: Path) -> None:
    root = tmp_path / "gpa"
    _write_gpa(root)
    with pytest.raises(MoconError, match="no sequence 34"):
        load_dataset("gpa", root)  # the test split 0, 34, 52: this fixture has two sequences
    (seq,) = load_dataset("gpa", root, sequences=[1], fps=30.0)
    assert seq.name == "gpa/0001/camera00" and seq.num_frames == 4 and seq.fps == 30.0
    # mm -> m and the Y-up world turned Z-up: (x, y, z) -> (x, -z, y).
    world = _gpa_world_mm(4) / 1000
    np.testing.assert_allclose(seq.joints, world @ up_rotation("+y").T, atol=1e-12)
    np.testing.assert_allclose(seq.joints[..., 2], world[..., 1], atol=1e-12)
    # The camera sees the same pixels before and after: x_cam = R X + 10 t (mm), OpenCV's Rodrigues R.
    R = Rotation.from_rotvec(GPA_RVEC).as_matrix()
    xc = (world[2] * 1000) @ R.T + 10 * GPA_T_CM
    uv = xc[:, :2] / xc[:, 2:] * 1000 + [960, 540]
    np.testing.assert_allclose(seq.camera.project(seq.joints[2]), uv, atol=1e-6)
    assert (seq.camera.width, seq.camera.height) == (1920, 1080)
    # Keypoints: COCO left ankle is GPA joint 31 (image 3 is the sequence's first frame).
    np.testing.assert_allclose(seq.keypoints[0, COCO["left_ankle"]], [31 + 200, 62, 1.0])
    assert seq.keypoints[0, COCO["nose"], 2] == 0.0
    # SMPL mapping: ankles 26/31, feet 27/32.
    assert seq.to_smpl[26] == JOINT_INDEX["right_ankle"] and seq.to_smpl[32] == JOINT_INDEX["left_foot"]
    # Scene mesh of scene 3, with the same transform into the sequence's world.
    assert seq.scene_mesh is not None and seq.scene_mesh.name == "scene_03.obj"
    v = np.array([0.0, 0.0, 1000.0, 1.0])
    np.testing.assert_allclose((seq.scene_to_world @ v)[:3], [0, -1, 0], atol=1e-12)
    (view1,) = load_dataset("gpa", root, sequences=[1], view=1)
    assert view1.num_frames == 2


def test_gpa_missing_files(tmp_path: Path) -> None:
    root = tmp_path / "gpa"
    _write_gpa(root)
    (root / gpa_mod.GROUPS).unlink()
    with pytest.raises(MoconError, match="group_5view_new_0to5.npy"):
        load_dataset("gpa", root, sequences=[1])


# -------------------------------------------------------------------------------------- 3DOH50K
OH_R = Rotation.from_rotvec([0.2, 0.3, -0.1]).as_matrix()
OH_T = np.array([0.1, 0.8, 3.5])


def _oh_world(t: int) -> np.ndarray:
    """(T, 24, 3) SMPL joints in metres in a -Y-up world (head below the feet along +y)."""
    rng = np.random.default_rng(1)
    base = rng.uniform(-0.3, 0.3, size=(24, 3))
    base[15, 1], base[7, 1], base[8, 1] = -1.6, -0.05, -0.05
    return base[None] + np.array([0.0, 0.0, 0.05]) * np.arange(t)[:, None, None]


def _oh_annotation(world: np.ndarray, img_path: str, i: int) -> dict:
    extri = np.eye(4)
    extri[:3, :3], extri[:3, 3] = OH_R, OH_T
    lsp = np.stack([np.arange(14.0) + i, np.arange(14.0) * 3], axis=-1)
    pose = np.zeros(72)
    pose[:3] = [0.3, 0.0, 0.1]
    return {
        "extri": extri.tolist(),
        "intri": [[1500.0, 0, 1024], [0, 1500.0, 768], [0, 0, 1]],
        "img_path": img_path,
        "bbox": [[0, 0], [10, 10]],
        "betas": [[0.5] * 10],
        "pose": [pose.tolist()],
        "trans": [[0.01, 0.02, 0.03]],
        "scale": [1.0],
        "smpl_joints_2d": np.zeros((24, 2)).tolist(),
        "smpl_joints_3d": (oh3d_mod.UNITS_PER_METRE * (world @ OH_R.T + OH_T)).tolist(),
        "lsp_joints_2d": lsp.tolist(),
        "lsp_joints_3d": np.zeros((14, 3)).tolist(),
        "mask_path": "masks/x.png",
    }


def test_oh3d_sequence_layout(tmp_path: Path) -> None:
    world = _oh_world(3)
    annots = {}
    for s in (13, 27, 29, 30):
        for f in (2, 0, 1):  # written out of order: frames are sorted by number
            annots[f"{s}_{f}"] = _oh_annotation(world[f], f"images\\{s:04d}\\Camera00\\{f:06d}.jpg", f)
    path = tmp_path / "3doh" / "testset" / "annots.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps(annots))
    seqs = list(load_dataset("3doh", tmp_path / "3doh"))
    assert [s.name for s in seqs] == ["3doh/0013/camera00", "3doh/0027/camera00", "3doh/0029/camera00"]
    seq = seqs[0]
    a = up_rotation("-y")
    np.testing.assert_allclose(seq.joints, world @ a.T, atol=1e-9)
    assert seq.joints[0, 15, 2] > seq.joints[0, 7, 2] + 1.0  # head above ankles: Z-up
    assert seq.to_smpl == tuple(range(24))
    np.testing.assert_allclose(seq.camera.project(seq.joints[1]), _project(world[1]), atol=1e-6)
    assert (seq.camera.width, seq.camera.height) == (2048, 1536)
    np.testing.assert_allclose(seq.keypoints[1, COCO["right_ankle"]], [0 + 1, 0, 1.0])
    np.testing.assert_allclose(seq.keypoints[2, COCO["left_wrist"]], [11 + 2, 33, 1.0])
    # Ground-truth SMPL motion carried into the Z-up world.
    m = seq.motion
    assert m is not None and m.num_frames == 3 and m.body_model == "smpl"
    np.testing.assert_allclose(m.shape, [0.5] * 10)
    r = Rotation.from_rotvec(m.poses[0, 0]).as_matrix()
    np.testing.assert_allclose(r, a @ Rotation.from_rotvec([0.3, 0.0, 0.1]).as_matrix(), atol=1e-9)
    p = world[0, 0]
    np.testing.assert_allclose(m.trans[0], a @ p - (p - [0.01, 0.02, 0.03]), atol=1e-9)


def _project(x: np.ndarray) -> np.ndarray:
    xc = x @ OH_R.T + OH_T
    return xc[:, :2] / xc[:, 2:] * 1500 + [1024, 768]


def test_oh3d_flat_release_layout(tmp_path: Path) -> None:
    world = _oh_world(2)
    annots = {f"{i:05d}": _oh_annotation(world[i], f"images\\{i:05d}.jpg", i) for i in (1, 0)}
    path = tmp_path / "testset" / "annots.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps(annots))
    with pytest.raises(MoconError, match="sequences='all'"):
        load_dataset("3doh", tmp_path)
    (seq,) = load_dataset("3doh", tmp_path, sequences="all")
    assert seq.name == "3doh/testset" and seq.num_frames == 2
    np.testing.assert_allclose(seq.joints[1], world[1] @ up_rotation("-y").T, atol=1e-9)
    with pytest.raises(MoconError, match="trainset/annots.json"):
        load_dataset("3doh", tmp_path, split="trainset")


# ---------------------------------------------------------------------------------------- AMASS
class _ToyBody(BodyModel):
    model_id = "toy"
    num_betas = 10

    def __init__(self) -> None:
        rng = np.random.default_rng(2)
        self.rest = torch.as_tensor(rng.uniform(-0.5, 0.5, size=(24, 3)))

    def rest_joints(self, shape: torch.Tensor) -> torch.Tensor:
        return self.rest + shape[0] * 0.01

    def forward(self, poses: torch.Tensor, trans: torch.Tensor, shape: torch.Tensor) -> BodyOutput:
        joints, rots = forward_kinematics(poses, trans, self.rest_joints(shape))
        return BodyOutput(joints=joints, keypoints=joints[:, :17], rotations=rots)

    def link_boxes(self, shape: torch.Tensor) -> LinkBoxes:  # pragma: no cover - unused
        raise NotImplementedError


def _write_amass(path: Path, t: int = 9) -> dict:
    rng = np.random.default_rng(3)
    data = {
        "poses": rng.normal(scale=0.3, size=(t, 156)),
        "trans": np.cumsum(np.full((t, 3), 0.01), axis=0),
        "betas": np.r_[1.0, np.zeros(15)],
        "mocap_framerate": np.array(120.0),
        "gender": np.array("female"),
        "dmpls": np.zeros((t, 8)),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **data)
    return data


def test_amass_layout(tmp_path: Path) -> None:
    data = _write_amass(tmp_path / "CMU" / "01" / "01_01_poses.npz")
    with pytest.raises(MoconError, match="body model"):
        list(load_dataset("amass", tmp_path))
    body = _ToyBody()
    (seq,) = load_dataset("amass", tmp_path, body=body)
    assert seq.name == "CMU/01/01_01_poses" and seq.fps == 120.0 and seq.num_frames == 9
    poses = data["poses"][:, :72].copy()
    poses[:, 66:] = 0.0  # SMPL-H -> SMPL: the hand joints 22, 23 have no counterpart
    shape = torch.zeros(10, dtype=torch.float64)
    shape[0] = 1.0
    ref = body(torch.as_tensor(poses.reshape(9, 24, 3)), torch.as_tensor(data["trans"]), shape).joints.numpy()
    np.testing.assert_allclose(seq.joints, ref, atol=1e-9)
    assert seq.motion is not None and seq.motion.gender == "female"
    (slow,) = load_dataset("amass", tmp_path, sequences=["CMU/01/01_01_poses"], body=body, fps=30.0)
    assert slow.fps == 30.0 and slow.num_frames == 3 and slow.motion.num_frames == 3
    np.testing.assert_allclose(slow.joints, ref[::4], atol=1e-9)
    with pytest.raises(MoconError, match="no such file"):
        load_dataset("amass", tmp_path, sequences=["CMU/01/missing"])


# ---------------------------------------------------------------------------------- the record
def test_sequence_resample_interpolates_and_validates() -> None:
    t = np.arange(6, dtype=np.float64)
    joints = np.stack([t, 2 * t, 0 * t], axis=-1)[:, None, :] * np.ones((1, 2, 1))
    seq = Sequence(
        name="x", fps=50.0, joints=joints, joint_names=("a", "b"), to_smpl=(0, -1), to_coco=(-1, -1)
    )
    out = seq.resample(30.0)  # 0.1 s of motion: frames at 0, 1/30, 2/30, 3/30 s
    assert out.num_frames == 4
    np.testing.assert_allclose(out.joints[:, 0, 0], np.arange(4) / 30 * 50, atol=1e-12)
    with pytest.raises(MoconError, match="to_smpl"):
        Sequence(name="x", fps=50.0, joints=joints, joint_names=("a", "b"), to_smpl=(0,), to_coco=(-1, -1))
    with pytest.raises(MoconError, match="distinct"):
        Sequence(name="x", fps=50.0, joints=joints, joint_names=("a", "b"), to_smpl=(3, 3), to_coco=(-1, -1))
