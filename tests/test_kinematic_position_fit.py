"""SMPL-tree poses fitted to 3D joint positions: a known FreeBody motion is recovered from its joints."""

from dataclasses import replace

import numpy as np
import pytest
import torch

from mocon.body.skeleton import JOINT_INDEX
from mocon.errors import MoconError
from mocon.formats.deepmimic import load_deepmimic
from mocon.kinematic import synthetic
from mocon.kinematic.position_fit import PositionFitConfig, fit_positions, smpl_targets, upright_root
from mocon.motion import Motion
from test_kinematic_helpers import body_model

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def body():
    return body_model()


def test_joints_of_a_known_motion_are_recovered(body):
    clip = load_deepmimic("walk", fps=30.0, body=body).slice(0, 8)
    truth = Motion(clip.poses, clip.trans, np.r_[0.8, -0.5, np.zeros(8)], 30.0)  # not the mean shape
    joints = synthetic.pose(truth, body).joints.numpy()
    targets = joints.copy()
    targets[:, JOINT_INDEX["spine2"]] = np.nan  # a joint the capture does not give
    # A weak shape prior: the shipped one (0.1) holds the shape near the mean, 8 mm off this shape.
    weak = replace(PositionFitConfig.default(), shape_prior=1e-3)
    res = fit_positions(targets, body, 30.0, config=weak)
    assert res.motion.num_frames == 8 and res.motion.fps == 30.0
    assert res.joint_error.max() < 0.005, res.joint_error  # the weighted joints, metres
    fitted = synthetic.pose(res.motion, body).joints.numpy()
    assert np.linalg.norm(fitted - joints, axis=-1).mean() < 0.01


def test_upright_root_faces_away_from_the_hip_line_and_bad_targets_raise(body):
    targets = np.full((1, 24, 3), np.nan)
    targets[0, JOINT_INDEX["left_hip"]] = (0.1, 0.0, 1.0)  # left hip towards +X: facing -Y
    targets[0, JOINT_INDEX["right_hip"]] = (-0.1, 0.0, 1.0)
    root = torch.as_tensor(upright_root(targets))
    rot = synthetic.pose(Motion(np.pad(root.numpy()[:, None], ((0, 0), (0, 23), (0, 0))), np.zeros((1, 3)),
                                np.zeros(10), 30.0), body).rotations[0, 0].numpy()  # fmt: skip
    np.testing.assert_allclose(rot @ [0, 1, 0], [0, 0, 1], atol=1e-9)  # canonical up is world up
    np.testing.assert_allclose(rot @ [0, 0, 1], [0, -1, 0], atol=1e-9)  # facing -Y
    with pytest.raises(MoconError, match="hip targets"):
        upright_root(np.full((2, 24, 3), np.nan))
    with pytest.raises(MoconError, match="two joints map to SMPL joint 'head'"):
        smpl_targets(np.zeros((1, 2, 3)), ["head", "head"])
    cfg = PositionFitConfig.default()
    cfg.weights = {"head": 1.0}
    with pytest.raises(MoconError, match="frame 0 has no weighted joint target"):
        fit_positions(targets, body, 30.0, config=cfg)
