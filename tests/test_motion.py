import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mocon.errors import MoconError
from mocon.motion import Motion


def _motion(t: int = 12, fps: float = 30.0) -> Motion:
    rng = np.random.default_rng(0)
    return Motion(
        poses=rng.normal(scale=0.3, size=(t, 24, 3)),
        trans=rng.normal(size=(t, 3)),
        shape=rng.normal(size=10),
        fps=fps,
        contacts=rng.random((t, 2)) > 0.5,
    )


def test_smoothing_along_a_direction_filters_only_that_component():
    """A walk along +X with a 0.1 m jitter along the depth axis d = (0, 1, 0) every other frame: the
    depth jitter is filtered away, X, Z and the poses are untouched."""
    m = _motion(t=60)
    m.trans[:, 0] = np.linspace(0.0, 2.0, 60)
    m.trans[:, 1] = 0.5 + 0.1 * (-1.0) ** np.arange(60)
    out = m.smoothed_along(np.array([0.0, 1.0, 0.0]), sigma=0.1)
    np.testing.assert_array_equal(out.trans[:, [0, 2]], m.trans[:, [0, 2]])
    np.testing.assert_array_equal(out.poses, m.poses)
    assert np.abs(np.diff(out.trans[5:-5, 1])).max() < 0.01 < np.abs(np.diff(m.trans[:, 1])).min()
    assert out.trans[:, 1].mean() == pytest.approx(0.5, abs=0.01)
    # a steady walk along d keeps its path to the ends (padded by point reflection, not by the end frame)
    np.testing.assert_allclose(m.smoothed_along(np.array([1.0, 0.0, 0.0]), 0.4).trans, m.trans, atol=1e-12)
    assert m.smoothed_along(np.array([0.0, 1.0, 0.0]), 0.0) is m
    with pytest.raises(MoconError, match="unit 3-vector"):
        m.smoothed_along(np.array([0.0, 2.0, 0.0]), 0.1)


def test_smoothing_keeps_a_steady_motion_up_to_its_ends():
    """A walk at 1.2 m/s turning its joints at a steady rate, low-passed: the first and last frames stay
    where they were and keep their speed (padded by point reflection; padding with the end frames moved
    the first frame 16 mm forward and cut its speed by 28% on make demo's fit), and a jitter is filtered."""
    t = np.arange(40) / 30.0
    m = _motion(t=40)
    m.trans = np.stack([1.2 * t, np.zeros(40), np.full(40, 0.9)], axis=1)
    m.poses = np.zeros((40, 24, 3))
    m.poses[:, 4, 0] = 0.2 + 0.5 * t  # a knee bending at 0.5 rad/s
    out = m.smoothed(1.0 / 30.0)
    np.testing.assert_allclose(out.trans, m.trans, atol=1e-9)
    np.testing.assert_allclose(out.poses[:, 4, 0], m.poses[:, 4, 0], atol=1e-3)
    jitter = m.trans.copy()
    jitter[:, 1] = 0.02 * (-1.0) ** np.arange(40)
    smooth = Motion(m.poses, jitter, m.shape, m.fps).smoothed(1.0 / 30.0).trans[:, 1]
    assert np.abs(smooth).max() < 0.5 * 0.02


def test_npz_round_trip_uses_amass_keys(tmp_path):
    m = _motion()
    path = tmp_path / "m.npz"
    m.save(path)
    with np.load(path) as raw:
        assert raw["poses"].shape == (12, 72)
        assert float(raw["mocap_framerate"]) == 30.0
        assert set(raw.files) >= {"poses", "trans", "betas", "mocap_framerate", "gender"}
    back = Motion.load(path)
    np.testing.assert_array_equal(back.poses, m.poses)
    np.testing.assert_array_equal(back.contacts, m.contacts)
    assert back.fps == 30.0 and back.body_model == "free"


def test_smplh_layout_keeps_body_joints(tmp_path):
    poses = np.random.default_rng(1).normal(size=(5, 156))
    np.savez(tmp_path / "a.npz", poses=poses, trans=np.zeros((5, 3)), betas=np.zeros(16),
             mocap_framerate=np.array(120.0), gender=np.array("female"))
    m = Motion.load(tmp_path / "a.npz")
    np.testing.assert_array_equal(m.poses[:, :22].reshape(5, -1), poses[:, :66])
    assert (m.poses[:, 22:] == 0).all() and m.gender == "female"


def test_resample_slerps_rotations_and_keeps_span():
    rot_a = np.zeros(3)
    rot_b = np.array([0.0, 0.0, np.pi / 2])
    poses = np.zeros((2, 24, 3))
    poses[1, 5] = rot_b
    m = Motion(poses, np.array([[0, 0, 0], [1.0, 0, 0]]), np.zeros(10), fps=1.0)
    up = m.resample(4.0)
    assert up.num_frames == 5 and up.duration == pytest.approx(m.duration)
    # halfway between identity and 90 deg about z is 45 deg about z
    half = Rotation.from_rotvec(up.poses[2, 5])
    assert half.magnitude() == pytest.approx(np.pi / 4)
    np.testing.assert_allclose(up.trans[2], [0.5, 0, 0])
    np.testing.assert_allclose(up.poses[:, 0], np.tile(rot_a, (5, 1)))


def test_nan_pose_names_field_and_frame():
    m = _motion()
    poses = m.poses.copy()
    poses[7, 3, 1] = np.nan
    with pytest.raises(MoconError, match=r"'poses'.*frame 7"):
        Motion(poses, m.trans, m.shape, m.fps)


def test_truncated_npz_is_a_clear_error(tmp_path):
    path = tmp_path / "m.npz"
    _motion().save(path)
    bad = tmp_path / "bad.npz"
    bad.write_bytes(path.read_bytes()[:200])
    with pytest.raises(MoconError, match="bad.npz"):
        Motion.load(bad)


def test_failed_save_leaves_no_file(tmp_path, monkeypatch):
    m = _motion()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", boom)
    with pytest.raises(OSError):
        m.save(tmp_path / "out.npz")
    assert list(tmp_path.iterdir()) == []
