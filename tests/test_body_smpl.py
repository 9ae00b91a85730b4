"""SMPLBody on a synthetic file in SMPL's layout (random but valid numbers; no licensed data)."""

from __future__ import annotations

import pickle
import sys
import types

import numpy as np
import pytest
import scipy.sparse
import smplx
import torch

from mocon.body import load_body_model
from mocon.body.kinematics import forward_kinematics
from mocon.body.skeleton import PARENTS
from mocon.body.smpl import COCO17_FROM_SMPL, SMPLBody
from mocon.errors import MoconError

V = 6890  # SMPL's topology (the COCO face keypoints use SMPL vertex ids up to 6260)


def fake_smpl(seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    # joints roughly on a human-sized tree; vertices scattered around the joints
    joints = rng.normal(0.0, 0.3, size=(24, 3))
    owner = rng.integers(0, 24, size=V)
    v_template = joints[owner] + rng.normal(0.0, 0.05, size=(V, 3))
    J = np.zeros((24, V))
    for j in range(24):
        ids = rng.choice(np.flatnonzero(owner == j), size=8, replace=False)
        w = rng.uniform(0.1, 1.0, size=8)
        J[j, ids] = w / w.sum()
    weights = rng.uniform(0.0, 0.1, size=(V, 24))
    weights[np.arange(V), owner] += 1.0
    weights /= weights.sum(1, keepdims=True)
    kintree = np.array([[4294967295, *PARENTS[1:]], list(range(24))], dtype=np.int64)
    return {
        "v_template": v_template,
        "f": rng.integers(0, V, size=(100, 3)).astype(np.uint32),
        "J_regressor": scipy.sparse.csc_matrix(J),
        "weights": weights,
        "posedirs": rng.normal(0.0, 1e-3, size=(V, 3, 207)),
        "shapedirs": rng.normal(0.0, 1e-2, size=(V, 3, 10)),
        "kintree_table": kintree,
    }


@pytest.fixture(scope="module")
def smpl_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("smpl")
    data = fake_smpl()
    path = d / "SMPL_NEUTRAL.pkl"
    with open(path, "wb") as fh:
        pickle.dump(data, fh, protocol=2)
    return path, data


def test_joints_match_regressor(smpl_file):
    path, data = smpl_file
    body = SMPLBody(path)
    assert body.model_id == "smpl" and body.num_betas == 10
    J = np.asarray(data["J_regressor"].todense())
    assert np.allclose(body.rest_joints(body.zero_shape()).numpy(), J @ data["v_template"], atol=1e-10)
    beta = torch.randn(10, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    shaped = data["v_template"] + data["shapedirs"] @ beta.numpy()
    assert np.allclose(body.rest_joints(beta).numpy(), J @ shaped, atol=1e-10)


def test_fk_matches_smplx_and_kinematics(smpl_file):
    path, data = smpl_file
    body = SMPLBody(path)
    g = torch.Generator().manual_seed(1)
    poses = 0.5 * torch.randn(3, 24, 3, dtype=torch.float64, generator=g)
    trans = torch.randn(3, 3, dtype=torch.float64, generator=g)
    beta = torch.randn(10, dtype=torch.float64, generator=g)
    out = body(poses, trans, beta)
    ref_j, ref_r = forward_kinematics(poses, trans, body.rest_joints(beta))
    assert torch.allclose(out.joints, ref_j, atol=1e-10)
    assert torch.allclose(out.rotations, ref_r, atol=1e-10)
    # smplx's own SMPL layer on the same file
    model = smplx.SMPL(model_path=str(path), dtype=torch.float64)
    so = model(betas=beta[None].expand(3, -1), global_orient=poses[:, 0],
               body_pose=poses[:, 1:].reshape(3, -1), transl=trans)
    assert torch.allclose(out.joints, so.joints[:, :24], atol=1e-8)
    for k, (kind, i) in enumerate(COCO17_FROM_SMPL):
        ref = so.vertices[:, i] if kind == "v" else so.joints[:, i]
        assert torch.allclose(out.keypoints[:, k], ref, atol=1e-8)
    # zero pose: rest joints plus translation
    z = body(torch.zeros(1, 24, 3, dtype=torch.float64), trans[:1], beta)
    assert torch.allclose(z.joints[0], body.rest_joints(beta) + trans[0], atol=1e-12)


def test_gradients_and_boxes(smpl_file):
    body = SMPLBody(smpl_file[0])
    poses = (0.3 * torch.randn(2, 24, 3, dtype=torch.float64)).requires_grad_()
    beta = torch.zeros(10, dtype=torch.float64, requires_grad=True)
    out = body(poses, torch.zeros(2, 3, dtype=torch.float64), beta)
    (out.keypoints.square().sum() + out.joints.square().sum()).backward()
    assert float(beta.grad.abs().sum()) > 0 and float(poses.grad.abs().sum()) > 0
    boxes = body.link_boxes(body.zero_shape())
    assert boxes.center.shape == (24, 3) and bool((boxes.half_extents > 0).all())
    # vertices scattered with sigma 5 cm around the owning joint: boxes of a few sigma
    assert bool((boxes.half_extents[[0, 1, 2, 3]] < 0.2).all()) and bool((boxes.half_extents > 0.05).all())


def test_npz_folder_and_factory(tmp_path, smpl_file):
    _, data = smpl_file
    arrays = {k: (np.asarray(v.todense()) if scipy.sparse.issparse(v) else v) for k, v in data.items()}
    npz = tmp_path / "model.npz"
    np.savez(npz, **arrays)
    a = SMPLBody(npz)
    b = load_body_model("smpl", smpl_path=str(smpl_file[0].parent))
    assert isinstance(b, SMPLBody) and b.path.name == "SMPL_NEUTRAL.pkl"
    beta = torch.full((10,), 0.3, dtype=torch.float64)
    assert torch.allclose(a.rest_joints(beta), b.rest_joints(beta), atol=1e-10)


def test_chumpy_pickle_without_chumpy(tmp_path, smpl_file):
    """The original SMPL pickles hold chumpy arrays: they load without chumpy installed."""
    _, data = smpl_file
    mod = types.ModuleType("chumpy.ch")

    class Ch:
        def __init__(self, x):
            self.x = x

        def __getstate__(self):
            return {"x": self.x, "_dirty_vars": set()}

    Ch.__module__ = "chumpy.ch"
    Ch.__qualname__ = "Ch"
    mod.Ch = Ch
    pkg = types.ModuleType("chumpy")
    pkg.ch = mod
    sys.modules["chumpy"], sys.modules["chumpy.ch"] = pkg, mod
    try:
        raw = dict(data, shapedirs=Ch(data["shapedirs"]), v_template=Ch(data["v_template"]))
        path = tmp_path / "basicModel_neutral_lbs_10_207_0_v1.0.0.pkl"
        with open(path, "wb") as fh:
            pickle.dump(raw, fh, protocol=2)
    finally:
        del sys.modules["chumpy.ch"], sys.modules["chumpy"]
    body = load_body_model("smpl", smpl_path=str(tmp_path))
    assert body.path == path
    assert np.allclose(body.v_template.numpy(), data["v_template"])


def test_errors_name_the_file(tmp_path, smpl_file):
    with pytest.raises(MoconError, match="unknown body model"):
        load_body_model("star")
    with pytest.raises(MoconError, match="needs the path"):
        load_body_model("smpl")
    with pytest.raises(MoconError, match="nope.pkl"):
        load_body_model("smpl", smpl_path=str(tmp_path / "nope.pkl"))
    with pytest.raises(MoconError, match="use body model 'smpl'"):
        load_body_model("free", smpl_path=str(smpl_file[0]))
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(MoconError, match="empty"):
        load_body_model("smpl", smpl_path=str(empty))
    _, data = smpl_file
    broken = {k: v for k, v in data.items() if k != "weights"}
    bad = tmp_path / "broken.pkl"
    bad.write_bytes(pickle.dumps(broken))
    with pytest.raises(MoconError, match=r"broken\.pkl.*weights"):
        load_body_model("smpl", smpl_path=str(bad))
    garbage = tmp_path / "garbage.pkl"
    garbage.write_bytes(b"not a pickle")
    with pytest.raises(MoconError, match="garbage.pkl"):
        SMPLBody(garbage)
    wrong_tree = dict(data, kintree_table=np.array([[4294967295] + [0] * 23, list(range(24))]))
    wt = tmp_path / "tree.pkl"
    wt.write_bytes(pickle.dumps(wrong_tree))
    with pytest.raises(MoconError, match="kintree_table"):
        SMPLBody(wt)
