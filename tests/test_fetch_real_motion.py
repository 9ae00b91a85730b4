"""scripts/fetch_real_motion.py's conversions, on files the tests write (the fetch itself needs the
registries and runs at training time only)."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from mocon.body.skeleton import JOINT_NAMES
from mocon.errors import MoconError
from mocon.formats.bvh import write_bvh
from mocon.formats.deepmimic import load_deepmimic
from mocon.kinematic import synthetic
from mocon.kinematic.fit import FitConfig, foot_points
from test_kinematic_helpers import body_model

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("fetch_real_motion", ROOT / "scripts" / "fetch_real_motion.py")
fetch = importlib.util.module_from_spec(spec)
sys.modules[spec.name] = fetch  # its dataclasses look their module up
spec.loader.exec_module(fetch)
torch.set_num_threads(1)

# A few of holosoma's MOCAP_DEMO_JOINTS, in a different order from SMPL's and with joints SMPL lacks.
HOLOSOMA = {"Hips": "pelvis", "Spine": None, "Spine1": None, "Neck": "neck", "Head": "head",
            "LeftShoulder": "left_collar", "LeftArm": "left_shoulder", "LeftForeArm": "left_elbow",
            "LeftHand": "left_wrist", "LeftHandIndex1": None, "RightShoulder": "right_collar",
            "RightArm": "right_shoulder", "RightForeArm": "right_elbow", "RightHand": "right_wrist",
            "LeftUpLeg": "left_hip", "LeftLeg": "left_knee", "LeftFoot": "left_ankle",
            "LeftToeBase": "left_foot", "RightUpLeg": "right_hip", "RightLeg": "right_knee",
            "RightFoot": "right_ankle", "RightToeBase": "right_foot", "LeftFootMod": None}  # fmt: skip


@pytest.fixture(scope="module")
def body():
    return body_model()


def _rest(body) -> np.ndarray:
    return body.rest_joints(body.zero_shape()).detach().numpy()


def test_bvh_in_centimetres_at_120_hz_becomes_a_grounded_freebody_motion(tmp_path, body):
    clip = load_deepmimic("walk", fps=120.0).slice(0, 24)
    path = tmp_path / "walk_cm.bvh"
    write_bvh(path, clip, _rest(body) * 1.1, scale=100.0)  # a taller person, in centimetres
    motion, err = fetch.convert_bvh(path, body, 30.0)
    assert motion.fps == 30.0 and motion.num_frames == 6
    assert err < 0.01, err  # the file's joints, fitted: FreeBody's own skeleton scaled, so nearly exact
    out = synthetic.pose(motion, body)
    sole = foot_points(body, out, torch.as_tensor(motion.shape), FitConfig.default()).numpy()
    assert abs(sole[..., 2].min()) < 1e-6  # on the ground
    stature = out.joints.numpy()[..., 15, 2].max() - sole[..., 2].min()
    assert 1.2 < stature < 1.8  # metres, FreeBody-sized: the centimetres and the 1.1 are scaled away


def test_a_leading_t_pose_frame_is_dropped(tmp_path, body):
    """The CMU BVHs open with a calibration T-pose; the conversion starts at the capture's first frame."""
    clip = load_deepmimic("walk", fps=120.0).slice(0, 25)
    clip.poses[0] = 0.0  # the rest (T) pose, ~1 rad from the walk's first frame
    path = tmp_path / "walk_tpose.bvh"
    write_bvh(path, clip, _rest(body))
    motion = fetch.without_rest_frame(fetch.read_bvh(path)[0])
    assert motion.num_frames == 24
    np.testing.assert_allclose(motion.poses[0], fetch.read_bvh(path)[0].poses[1], atol=1e-9)
    kept = fetch.read_bvh(tmp_path / "walk_tpose.bvh")[0].slice(1)
    assert fetch.without_rest_frame(kept).num_frames == 24  # a capture without one is left whole


def test_positions_only_capture_is_fitted_with_a_small_joint_error(body):
    truth = load_deepmimic("walk", fps=120.0, body=body).slice(0, 9)  # the capture at 120 Hz
    joints = synthetic.pose(truth, body).joints.numpy()
    spine = joints[:, JOINT_NAMES.index("spine1")] + 0.05  # placed unlike SMPL's: not fitted
    points = np.stack([joints[:, JOINT_NAMES.index(s)] if s else spine for s in HOLOSOMA.values()], axis=1)
    motion, err = fetch.convert_positions(points, list(HOLOSOMA), body, 120.0, 30.0, "climb")
    assert motion.num_frames == 3 and motion.fps == 30.0
    assert err < 0.005, err
    fitted = synthetic.pose(motion, body).joints.numpy()
    ankle = JOINT_NAMES.index("left_ankle")
    assert np.linalg.norm(fitted[:, ankle] - joints[::4, ankle], axis=-1).max() < 0.01


def test_joint_names_are_read_from_the_source_without_importing_it():
    text = 'from x import y\nOTHER = ["a"]\nMOCAP_DEMO_JOINTS = [\n    "Hips",\n    "Spine",\n]\n'
    assert fetch.joint_names(text) == ["Hips", "Spine"]
    with pytest.raises(MoconError, match="MOCAP_DEMO_JOINTS"):
        fetch.joint_names("OTHER = [1]\n")
    ramp = np.arange(5.0)[:, None, None] * [1.0, 0.0, 0.0]  # 5 frames at 120 Hz
    np.testing.assert_allclose(fetch.resample_positions(ramp, 120.0, 30.0), [[[0.0, 0, 0]], [[4.0, 0, 0]]])
