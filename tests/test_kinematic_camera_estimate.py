"""The camera estimated from the keypoints (mocon.kinematic.camera_estimate) on synthetic views of the
DeepMimic walk, its camera file, and ``mocon fit`` without ``--camera``."""

import numpy as np
import pytest

from mocon.cli import main
from mocon.errors import MoconError
from mocon.formats.deepmimic import load_deepmimic
from mocon.kinematic import synthetic
from mocon.kinematic.camera import Camera, fov_focal
from mocon.kinematic.camera_estimate import (
    ESTIMATED_CAMERA_FILE,
    CameraEstimateConfig,
    camera_from_detections,
    estimate_camera,
    walking_speed,
)
from mocon.kinematic.camera_files import load_camera
from test_kinematic_helpers import body_model

F0 = fov_focal(1280, 720)  # the image-size focal guess


@pytest.fixture(scope="module")
def body():
    return body_model()


@pytest.fixture(scope="module")
def walk(body):
    m = synthetic.place_on_ground(load_deepmimic("walk", fps=30.0, body=body), body)
    return m, synthetic.pose(m, body).joints.numpy()


def _view(walk, body, h, pitch, focal_scale, distance, azimuth, seed=0):
    m, joints = walk
    cam = synthetic.pitched_camera(joints, distance, azimuth, h, pitch, focal_scale * F0)
    return synthetic.observe(m, body, cam, noise_px=3.0, dropout=0.05, seed=seed)


# (camera height m, pitch deg down, focal / image-size guess, distance m, azimuth deg): walks that come
# nearer or go away, whether the focal length is determined (else held at the image-size guess), and
# the bound on the height's error (m): 15 cm, but 20 cm where the focal length is solved as well.
CASES = [(0.8, 0.0, 1.0, 4.0, -60.0, False, 0.15), (1.5, 10.0, 1.0, 4.0, -45.0, False, 0.15),
         (2.0, 20.0, 0.8, 3.3, -60.0, True, 0.20)]  # fmt: skip
# Walks across the view at one distance: the height is not determined (the standard test camera's
# 1.2 m level, and 1.5 m / 10 deg down).
ACROSS = [(1.2, 0.0, 1.0, 4.5, -90.0), (1.5, 10.0, 1.0, 4.0, -90.0)]


@pytest.mark.parametrize("case", CASES)
def test_estimate_recovers_a_virtual_camera(walk, body, case):
    """3 px noise, 5% drop-outs. Measured (experiments/camera_estimate_synthetic.py, seed 0): height
    +3.8 / -3.7 / -9.3 % (+3 / -6 / -19 cm), pitch +0.3 / -1.1 / -1.3 deg, focal held / held / -13 %."""
    *view, focal_free, height_bound = case
    h, pitch, fs, dist, az = view
    obs = _view(walk, body, *view)
    est = estimate_camera(obs.keypoints, obs.camera.width, obs.camera.height, body)
    assert list(est.held) == ([] if focal_free else ["focal"]), est.summary()
    assert abs(est.height_m - h) < height_bound, est.summary()
    assert abs(est.pitch_deg - pitch) < 4.0, est.summary()
    assert abs(est.focal_px / (fs * F0) - 1.0) < 0.15, est.summary()
    assert abs(est.roll_deg) < 3.0, est.summary()
    # the camera it builds is the one it reports: centre at the height, the ground ahead of it
    assert est.camera.center == pytest.approx([0.0, 0.0, est.height_m])
    assert est.camera.focal == pytest.approx(est.focal_px)
    assert (est.camera.depth(np.array([[0.0, 4.0, 0.0]])) > 0).all()


@pytest.mark.parametrize("case", ACROSS)
def test_walk_across_the_view_holds_height_and_focal_at_the_prior(walk, body, case):
    """The height's posterior std (measured 15%) exceeds the 10% bound: the height is the prior's 1.4 m
    (it was +46% / +43% left free), the focal length the image-size guess (+0% / +13%), the pitch the
    one that puts the feet on the ground from there (measured +2.3 / -1.7 deg)."""
    h, pitch, *_ = case
    obs = _view(walk, body, *case)
    # with the frame rate the walking speed could set the height, but across the view at one distance
    # the speed is the same from any height (module docstring): the prior's stays
    est = estimate_camera(obs.keypoints, obs.camera.width, obs.camera.height, body, fps=30.0)
    assert est.height_from_speed is None, est.summary()
    cfg = CameraEstimateConfig.default()
    assert sorted(est.held) == ["focal", "height"], est.summary()
    assert all(std > cfg.max_posterior_std[key] for std, key in zip(
        (est.held["focal"], est.held["height"]), ("focal_log", "height_log"), strict=True))  # fmt: skip
    assert est.height_m == pytest.approx(cfg.prior["height_m"])
    assert est.focal_px == pytest.approx(F0)
    assert abs(est.pitch_deg - pitch) < 4.0, est.summary()
    assert abs(est.roll_deg) < 3.0, est.summary()
    line = est.summary()
    estimated, held = line.split("; not determined by the keypoints, held at the prior: ")
    assert "pitch" in estimated and "roll" in estimated and "height" not in estimated, line
    assert "height 1.40 m (posterior std " in held, line
    assert "focal 1469 px = 53 deg diagonal (posterior std " in held, line
    assert "% (log) > 10.0% (log): the person's distance to the camera barely changes)" in held, line


def _walk_speed(walk) -> float:
    """The clip's mean horizontal root speed (m/s; the DeepMimic walk: 0.93)."""
    _, joints = walk
    return float(np.linalg.norm(np.diff(joints[:, 0, :2], axis=0), axis=1).mean() * 30.0)


def test_the_walking_speed_sets_a_height_the_keypoints_leave_open(walk, body):
    """A street camera 6 m up, 15 deg down, the walk 20 m away coming nearer at 45 deg: the person's size
    barely changes, so the height is held; at the prior's 1.4 m the pitch comes out 2 deg and the walk
    is stretched. Given the walk's own speed the profile finds the height (measured 6.06 / 6.00 m,
    pitch 14.7 / 14.5 deg, seeds 0 / 1); the shipped 1.35 m/s (this walk is a slow 0.93) gives 3.9 m."""
    obs = _view(walk, body, 6.0, 15.0, 1.0, 20.0, -45.0)
    w, h = obs.camera.width, obs.camera.height
    held = estimate_camera(obs.keypoints, w, h, body)
    assert "height" in held.held and held.height_from_speed is None
    assert held.height_m == pytest.approx(1.4) and abs(held.pitch_deg - 15.0) > 10.0, held.summary()
    speed = _walk_speed(walk)
    cfg = CameraEstimateConfig.default(walking_speed={**CameraEstimateConfig.default().walking_speed,
                                                      "speed_mps": speed})  # fmt: skip
    est = estimate_camera(obs.keypoints, w, h, body, cfg, fps=30.0)
    assert est.height_from_speed == pytest.approx(speed), est.summary()
    assert abs(est.height_m - 6.0) < 0.3, est.summary()
    assert abs(est.pitch_deg - 15.0) < 1.5, est.summary()
    assert f"height {est.height_m:.2f} m from the person's walking speed ({speed:.2f} m/s" in est.summary()
    # the default speed moves the height the right way from the prior's
    default = estimate_camera(obs.keypoints, w, h, body, fps=30.0)
    assert 2.5 < default.height_m < 6.0 and default.pitch_deg > 5.0, default.summary()


def test_walking_speed_is_robust_to_a_detector_that_jumps_to_someone_else():
    t = np.arange(60) / 10.0  # 6 s at 10 fps, 1.2 m/s along +x
    ground = np.stack([1.2 * t, np.zeros_like(t)], axis=1)
    ground[25:33] += [7.0, 3.0]  # 0.8 s of another person far off
    assert walking_speed(ground, t, 1.0) == pytest.approx(1.2, rel=0.02)
    assert walking_speed(np.zeros((60, 2)), t, 1.0) == 0.0
    assert walking_speed(ground[:2], t[:2], 1.0) == 0.0  # too few points in any window


def test_a_bad_walking_speed_profile_is_named():
    walk = CameraEstimateConfig.default().walking_speed
    with pytest.raises(MoconError, match="walking_speed.heights must be"):
        CameraEstimateConfig.default(walking_speed={**walk, "heights": [5.0, 1.0, 12]})
    with pytest.raises(MoconError, match="unknown field"):
        CameraEstimateConfig.default(walking_speed={**walk, "speed": 1.3})


def test_posterior_std_bounds_must_be_positive():
    with pytest.raises(MoconError, match="max_posterior_std needs a positive height_log"):
        CameraEstimateConfig.default(max_posterior_std={"focal_log": 0.1, "pitch_deg": 5.0, "roll_deg": 2.0})


def test_estimated_camera_file_round_trips_and_too_few_frames_fall_back(walk, body, tmp_path, capsys):
    obs = _view(walk, body, *CASES[1][:5])
    track = obs.track()
    cam = camera_from_detections(track, body, tmp_path)
    out = capsys.readouterr().out
    assert out.startswith("camera estimated from ") and out.count("\n") == 1
    loaded = load_camera(tmp_path / ESTIMATED_CAMERA_FILE, image_size=(1280, 720))
    assert not loaded.distorted
    for name in ("K", "R", "t"):
        np.testing.assert_allclose(getattr(loaded.camera, name), getattr(cam, name), atol=1e-12)

    blind = track.keypoints.copy()
    blind[5:, 15:17] = 0.0  # no ankles after frame 4: no ground level
    (tmp_path / "none").mkdir()
    fallback = camera_from_detections(type(track)(blind, 30.0, 1280, 720, "blind"), body, tmp_path / "none")
    err = capsys.readouterr().err
    assert "warning: blind: no camera estimate (only " in err
    assert "of 39 frames show the ankles and 2 more of hips, shoulders, head" in err and "8 needed" in err
    default = Camera.default_for_image(1280, 720)
    np.testing.assert_allclose(fallback.R, default.R)
    np.testing.assert_allclose(fallback.t, default.t)
    assert not list((tmp_path / "none").iterdir())


def test_cli_fit_without_camera_writes_the_estimate(walk, body, tmp_path, capsys):
    obs = _view(walk, body, *CASES[1][:5])
    kp = tmp_path / "kp.npz"
    np.savez(kp, keypoints=obs.keypoints[:20], fps=30.0)
    out = tmp_path / "out" / "ref.npz"
    args = ["fit", str(kp), "-o", str(out), "--width", "1280", "--height", "720", "--quiet",
            "--iterations-scale", "0.1", "--no-scene", "--motion-prior", "none"]  # fmt: skip
    assert main(args) == 0
    assert out.is_file()
    assert "camera estimated from 18 frames" in capsys.readouterr().out  # 2 miss an ankle or a hip
    cam = load_camera(out.parent / ESTIMATED_CAMERA_FILE).camera
    assert (cam.width, cam.height) == (1280, 720)
    assert 1.0 < cam.center[2] < 2.0
