import joblib
import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from mocon.errors import MoconError
from mocon.formats.estimators import SMPL_REST_PELVIS, read_gvhmr, read_wham


def _upright_y_up(t: int) -> tuple[np.ndarray, np.ndarray]:
    """A person standing in a Y-up world (identity root: SMPL's canonical frame is Y-up), walking +Z."""
    poses = np.zeros((t, 72))
    poses[:, 3 * 4] = 0.3  # left knee
    trans = np.zeros((t, 3))
    trans[:, 2] = np.linspace(0, 1, t)
    trans[:, 1] = 0.9
    return poses, trans


def test_wham_world_motion_becomes_z_up(tmp_path):
    poses, trans = _upright_y_up(8)
    result = {0: {"pose_world": poses, "trans_world": trans, "betas": np.ones((8, 10)),
                  "pose": poses * 0, "trans": trans * 0, "frame_ids": np.arange(8)}}
    path = tmp_path / "wham_output.pkl"
    joblib.dump(result, path)
    m = read_wham(path, fps=25.0)
    assert m.num_frames == 8 and m.fps == 25.0 and m.body_model == "smpl"
    np.testing.assert_allclose(m.shape, np.ones(10))
    # the canonical up (+Y) now points along world +Z
    up = Rotation.from_rotvec(m.poses[0, 0]).apply([0, 1, 0])
    np.testing.assert_allclose(up, [0, 0, 1], atol=1e-12)
    # pelvis height 0.9 + rest pelvis y becomes z; walking +Z (Y-up world) becomes -Y
    pelvis = m.trans + SMPL_REST_PELVIS
    np.testing.assert_allclose(pelvis[:, 2], 0.9 + SMPL_REST_PELVIS[1], atol=1e-12)
    np.testing.assert_allclose(pelvis[-1, 1] - pelvis[0, 1], -1.0, atol=1e-12)
    np.testing.assert_allclose(m.poses[:, 4, 0], 0.3)  # body joints untouched


def test_gvhmr_global_params(tmp_path):
    poses, trans = _upright_y_up(5)
    g = {"global_orient": torch.tensor(poses[:, :3]), "body_pose": torch.tensor(poses[:, 3:66]),
         "betas": torch.zeros(5, 10), "transl": torch.tensor(trans)}
    path = tmp_path / "hmr4d_results.pt"
    torch.save({"smpl_params_global": g, "K_fullimg": torch.eye(3)}, path)
    m = read_gvhmr(path)
    assert m.num_frames == 5
    np.testing.assert_allclose(Rotation.from_rotvec(m.poses[2, 0]).apply([0, 1, 0]), [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(m.poses[:, 4, 0], 0.3)


def test_bad_estimator_files_are_clear_errors(tmp_path):
    bad = tmp_path / "wham_output.pkl"
    joblib.dump({0: {"pose_world": np.zeros((4, 70)), "trans_world": np.zeros((4, 3))}}, bad)
    with pytest.raises(MoconError, match=r"wham_output.pkl: field 'pose_world' must be \(T, 72\)"):
        read_wham(bad)
    short = tmp_path / "hmr4d_results.pt"
    g = {"global_orient": torch.zeros(5, 3), "body_pose": torch.zeros(4, 63), "betas": torch.zeros(5, 10),
         "transl": torch.zeros(5, 3)}
    torch.save({"smpl_params_global": g}, short)
    with pytest.raises(MoconError, match=r"'body_pose' must be \(5, 63\)"):
        read_gvhmr(short)
    (tmp_path / "junk.pt").write_bytes(b"not a torch file")
    with pytest.raises(MoconError, match="junk.pt"):
        read_gvhmr(tmp_path / "junk.pt")
