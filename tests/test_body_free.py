"""FreeBody: shape space, posing, differentiability, and accuracy against anny itself."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from mocon.body import load_body_model
from mocon.body.free import DATA_PATH, FreeBody
from mocon.body.skeleton import COCO17_PARENT, JOINT_INDEX, JOINT_MIRROR, PARENTS
from mocon.errors import MoconError

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def body() -> FreeBody:
    return FreeBody()


def bone_length(j: torch.Tensor, name: str) -> float:
    i = JOINT_INDEX[name]
    return float((j[i] - j[PARENTS[i]]).norm())


def test_data_file_small_and_factory(body):
    assert DATA_PATH.stat().st_size < 1_000_000
    assert isinstance(load_body_model(), FreeBody)
    assert body.model_id == "free" and body.num_betas == 10


def test_zero_pose_gives_rest_joints(body):
    beta = torch.randn(10, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    t = torch.tensor([[0.3, -0.2, 1.5]], dtype=torch.float64)
    out = body(torch.zeros(1, 24, 3, dtype=torch.float64), t, beta)
    assert torch.allclose(out.joints[0], body.rest_joints(beta) + t, atol=1e-12)
    assert torch.allclose(out.keypoints[0], body.rest_keypoints(beta) + t, atol=1e-12)
    assert torch.allclose(out.rotations, torch.eye(3, dtype=torch.float64).expand(1, 24, 3, 3))


def test_rest_pose_is_smpl_t_pose(body):
    j = body.rest_joints(body.zero_shape())
    for side, sign in (("left", 1.0), ("right", -1.0)):
        arm = j[JOINT_INDEX[f"{side}_wrist"]] - j[JOINT_INDEX[f"{side}_shoulder"]]
        arm = arm / arm.norm()
        assert float(arm[0]) * sign > 0.999  # horizontal along +-X, left arm at +X
    # Y up: head above pelvis above ankles; feet point forward (+Z) from the ankles
    assert j[JOINT_INDEX["head"], 1] > j[0, 1] > j[JOINT_INDEX["left_ankle"], 1]
    assert j[JOINT_INDEX["left_foot"], 2] - j[JOINT_INDEX["left_ankle"], 2] > 0.08
    kp = body.rest_keypoints(body.zero_shape())
    assert kp[0, 2] > j[JOINT_INDEX["head"], 2] + 0.05  # the nose is in front of the head (+Z)
    assert 1.55 < float(body.stature(body.zero_shape())) < 1.95


def test_heights_change_bone_lengths(body):
    short = body.rest_joints(body.shape_from_phenotype(height=0.1))
    tall = body.rest_joints(body.shape_from_phenotype(height=0.7))
    for name in ("left_knee", "left_ankle", "left_elbow", "spine3"):
        assert bone_length(tall, name) > 1.08 * bone_length(short, name), name
    s_short = float(body.stature(body.shape_from_phenotype(height=0.1)))
    s_tall = float(body.stature(body.shape_from_phenotype(height=0.7)))
    assert s_tall - s_short > 0.3
    for target in (1.55, 1.80, 2.10):
        beta = body.shape_for_stature(target, gender=1.0)
        assert abs(float(body.stature(beta)) - target) < 1e-6
    with pytest.raises(MoconError):
        body.shape_from_phenotype(shoe_size=0.3)


def test_shapes_are_left_right_symmetric(body):
    g = torch.Generator().manual_seed(1)
    mirror = torch.tensor([-1.0, 1.0, 1.0], dtype=torch.float64)
    for _ in range(5):
        beta = torch.randn(10, dtype=torch.float64, generator=g)
        j = body.rest_joints(beta)
        jm = j[list(JOINT_MIRROR)] * mirror
        assert float((jm - j).norm(dim=-1).max()) < 2e-3
        boxes = body.link_boxes(beta)
        assert torch.allclose(boxes.half_extents[list(JOINT_MIRROR)], boxes.half_extents, atol=2e-3)


def test_link_boxes_plausible(body):
    beta = body.zero_shape()
    boxes = body.link_boxes(beta)
    assert boxes.center.shape == (24, 3) and bool((boxes.half_extents > 0).all())
    j = body.rest_joints(beta)
    ua = JOINT_INDEX["left_shoulder"]
    # upper-arm box lies between shoulder and elbow, long along X
    assert 0.05 < float(boxes.center[ua, 0]) < float(j[JOINT_INDEX["left_elbow"], 0] - j[ua, 0])
    assert boxes.half_extents[ua, 0] > 2 * boxes.half_extents[ua, 1]
    # ankle and foot joints share the foot box; its sole is the body's lowest point
    la, lf = JOINT_INDEX["left_ankle"], JOINT_INDEX["left_foot"]
    assert torch.allclose(boxes.center[la] + j[la], boxes.center[lf] + j[lf], atol=1e-9)
    sole = float(j[la, 1] + boxes.center[la, 1] - boxes.half_extents[la, 1])
    top = float((j[JOINT_INDEX["head"]] + boxes.center[15] + boxes.half_extents[15])[1])
    assert abs((top - sole) - float(body.stature(beta))) < 0.03


def test_keypoints_rigid_with_parent(body):
    g = torch.Generator().manual_seed(2)
    poses = torch.randn(3, 24, 3, dtype=torch.float64, generator=g) * 0.5
    beta = torch.randn(10, dtype=torch.float64, generator=g)
    out = body(poses, torch.zeros(3, 3, dtype=torch.float64), beta)
    p = list(COCO17_PARENT)
    d_rest = body.keypoint_offsets(beta).norm(dim=-1)
    d_posed = (out.keypoints - out.joints[:, p]).norm(dim=-1)
    assert torch.allclose(d_posed, d_rest.expand_as(d_posed), atol=1e-10)
    bones = body.rest_joints(beta)[1:] - body.rest_joints(beta)[list(PARENTS[1:])]
    posed = out.joints[:, 1:] - out.joints[:, list(PARENTS[1:])]
    assert torch.allclose(posed.norm(dim=-1), bones.norm(dim=-1).expand(3, -1), atol=1e-10)


def test_gradients_flow_to_shape_and_pose(body):
    poses = (0.2 * torch.randn(2, 24, 3, dtype=torch.float64)).requires_grad_()
    trans = torch.zeros(2, 3, dtype=torch.float64, requires_grad=True)
    beta = torch.zeros(10, dtype=torch.float64, requires_grad=True)
    out = body(poses, trans, beta)
    (out.joints.square().sum() + out.keypoints.square().sum()).backward()
    assert beta.grad is not None and float(beta.grad.abs().sum()) > 0
    assert float(poses.grad[:, 1:].abs().sum()) > 0 and float(trans.grad.abs().sum()) > 0
    # float32 inputs are accepted
    o32 = body(poses.detach().float(), trans.detach().float(), beta.detach().float())
    assert o32.joints.dtype == torch.float32


def test_no_anny_at_run_time():
    code = ("import sys; from mocon.body.free import FreeBody; b = FreeBody(); "
            "b(*[__import__('torch').zeros(1, 24, 3).double(), __import__('torch').zeros(1, 3).double()],"
            " b.zero_shape()); assert 'anny' not in sys.modules, 'anny imported'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_invalid_data_file(tmp_path):
    bad = tmp_path / "freebody.npz"
    np.savez(bad, mean=np.zeros(3))
    with pytest.raises(MoconError, match="freebody.npz"):
        FreeBody(bad)


def _derive_module():
    spec = importlib.util.spec_from_file_location("derive_freebody", ROOT / "scripts" / "derive_freebody.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_accuracy_against_anny(body):
    """Held-out phenotypes (a seed the derivation did not use), at rest and in random poses: FreeBody
    (shape from the phenotype map) against anny posed with the same joint rotations."""
    d = _derive_module()
    torch.set_num_threads(2)
    rig = d.AnnyRig()
    phen = d.sample_phenotypes(8, seed=777)
    betas = torch.stack([body.shape_from_phenotype(**dict(zip(d.PHENOTYPES, p, strict=True))) for p in phen])
    with torch.no_grad():
        f = rig.features(rig.phenotype_tensor(phen))
    rest_err = torch.stack([(body.rest_joints(b) - j).norm(dim=-1).mean()
                            for b, j in zip(betas, f["joints"], strict=True)])
    kp_err = torch.stack([(body.rest_keypoints(b) - k).norm(dim=-1).mean()
                          for b, k in zip(betas, f["keypoints"], strict=True)])
    poses = d.random_poses(8, seed=778)
    trans = 0.5 * torch.randn(8, 3, dtype=torch.float64, generator=torch.Generator().manual_seed(3))
    je, ke = d.posed_errors(rig, body, phen, betas, poses, trans)
    print(f"rest joints {1000 * rest_err.mean():.2f} mm, rest keypoints {1000 * kp_err.mean():.2f} mm, "
          f"posed joints {1000 * je.mean():.2f} mm, posed keypoints {1000 * ke.mean():.2f} mm")
    assert float(rest_err.mean()) < 3e-3
    assert float(kp_err.mean()) < 4e-3
    assert je.mean() < 4e-3
    assert ke.mean() < 15e-3
