"""Camera files: our JSON (K or fx/fy/cx/cy), OpenCV FileStorage calibrations, Anipose / Pose2Sim TOML;
the lens distortion undone on the keypoints (checked against OpenCV's own projection)."""

import json

import cv2
import numpy as np
import pytest

from mocon.cli import main
from mocon.errors import MoconError
from mocon.formats.keypoints import KeypointTrack, write_kp_json
from mocon.kinematic.camera import Camera
from mocon.kinematic.camera_files import camera_for_track, load_camera

K = np.array([[1400.0, 0.0, 955.0], [0.0, 1390.0, 545.0], [0.0, 0.0, 1.0]])
DIST5 = np.array([-0.28, 0.09, 0.001, -0.0008, -0.012])  # k1 k2 p1 p2 k3: a wide-angle action camera
DIST8 = np.array([0.8, -0.2, 0.0005, 0.0007, 0.02, 0.2, -0.05, 0.03])  # rational model
FISHEYE = np.array([0.05, -0.01, 0.003, -0.0005])


def _scene() -> tuple[Camera, np.ndarray]:
    """A calibrated camera 3.5 m from a person-sized cloud of points that fills most of the image."""
    view = Camera.look_at((0.8, -3.5, 1.4), (0.0, 0.0, 0.9), 1920, 1080)
    cam = Camera(K=K, R=view.R, t=view.t, width=1920, height=1080)
    rng = np.random.default_rng(0)
    pts = rng.uniform((-1.2, -0.4, 0.0), (1.2, 0.4, 1.9), size=(12 * 17, 3))  # 12 frames of 17 keypoints
    return cam, pts


def _write_opencv(path, **fields) -> None:
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    for name, value in fields.items():
        fs.write(name, value)
    fs.release()


def _toml_camera(key: str, name: str, cam: Camera, dist, fisheye: bool | None = None) -> str:
    rvec = cv2.Rodrigues(cam.R)[0].ravel()
    lines = [f"[{key}]", f'name = "{name}"', f"size = [ {cam.width}, {cam.height},]",
             f"matrix = {json.dumps(cam.K.tolist())}", f"distortions = {json.dumps(list(dist))}",
             f"rotation = {json.dumps(rvec.tolist())}",
             f"translation = {json.dumps(cam.t.tolist())}"]  # fmt: skip
    if fisheye is not None:
        lines.append(f"fisheye = {str(fisheye).lower()}")
    return "\n".join(lines) + "\n\n"


def _same(a: Camera, b: Camera) -> None:
    np.testing.assert_allclose(a.K, b.K, atol=1e-9)
    np.testing.assert_allclose(a.R, b.R, atol=1e-9)
    np.testing.assert_allclose(a.t, b.t, atol=1e-9)
    assert (a.width, a.height) == (b.width, b.height)


def test_our_json_with_fx_fy_cx_cy_and_distortion(tmp_path):
    cam, _ = _scene()
    p = tmp_path / "cam.json"
    fields = {"width": 1920, "height": 1080, "fx": 1400.0, "fy": 1390.0, "cx": 955.0, "cy": 545.0,
              "R": cam.R.tolist(), "t": cam.t.tolist()}  # fmt: skip
    p.write_text(json.dumps(fields))
    for loaded in (Camera.load(p), load_camera(p).camera):  # not the image-size guess
        _same(loaded, cam)
    assert not load_camera(p).distorted
    p.write_text(json.dumps({**fields, "K": K.tolist(), "distortion": DIST5.tolist()}))  # K agrees
    cal = load_camera(p)
    _same(cal.camera, cam)
    np.testing.assert_array_equal(cal.distortion, DIST5)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"focal": 1400.0}, "unknown field.*'focal'"),
        ({"K": (K * [[1.01], [1], [1]]).tolist()}, "'K' and 'fx'.*disagree"),
        ({"fov_deg": 60.0}, "'fov_deg' contradicts"),
        ({"fy": None}, "missing field.*'fy'"),
        ({"distortion": [0.1, 0.2, 0.3]}, "'distortion' has 3 coefficients"),
        ({"K": [[1400, 0, 955], [0, 1390, 545], [0, 0.1, 1]], "fx": None, "fy": None, "cx": None,
          "cy": None}, "'K' must be upper triangular"),  # fmt: skip
    ],
)
def test_our_json_rejects_unknown_and_contradictory_fields(tmp_path, change, match):
    cam, _ = _scene()
    fields = {"width": 1920, "height": 1080, "fx": 1400.0, "fy": 1390.0, "cx": 955.0, "cy": 545.0,
              "R": cam.R.tolist(), "t": cam.t.tolist(), **change}  # fmt: skip
    p = tmp_path / "cam.json"
    p.write_text(json.dumps({k: v for k, v in fields.items() if v is not None}))
    with pytest.raises(MoconError, match=match) as err:
        load_camera(p)
    assert str(p) in str(err.value)


@pytest.mark.parametrize("suffix", [".yml", ".xml", ".json"])
def test_opencv_filestorage_calibration(tmp_path, suffix):
    cam, _ = _scene()
    rvec = cv2.Rodrigues(cam.R)[0]
    p = tmp_path / f"calib{suffix}"
    meta = {"calibration_time": "today", "nframes": 24, "board_width": 9, "board_height": 6,
            "square_size": 0.025, "flags": 0, "avg_reprojection_error": 0.21}  # fmt: skip
    _write_opencv(p, **meta, image_width=1920, image_height=1080, camera_matrix=K, rvec=rvec,
                  distortion_coefficients=DIST5.reshape(-1, 1), tvec=cam.t.reshape(3, 1))  # fmt: skip
    cal = load_camera(p)
    _same(cal.camera, cam)
    np.testing.assert_allclose(cal.distortion, DIST5)
    assert not cal.fisheye
    # the pose as R / t, and both spellings when they agree
    _write_opencv(p, image_width=1920, image_height=1080, camera_matrix=K, R=cam.R, t=cam.t, rvec=rvec)
    _same(load_camera(p).camera, cam)


def test_opencv_intrinsics_only_and_errors(tmp_path):
    p = tmp_path / "intrinsics.yml"
    _write_opencv(p, camera_matrix=K, distortion_coefficients=DIST5)
    with pytest.raises(MoconError, match="'image_width', 'image_height'"):
        load_camera(p)
    cam = load_camera(p, image_size=(1920, 1080)).camera  # the size from the keypoints
    default = Camera.default_for_image(1920, 1080)  # no pose in the file: level, 1 m up
    np.testing.assert_allclose(cam.K, K)
    np.testing.assert_allclose(cam.R, default.R)
    np.testing.assert_allclose(cam.t, default.t)
    bad = {
        "unknown field.*'rectification_matrix'": {"rectification_matrix": np.eye(3)},
        "'rvec' and 'R' give different rotations": {"rvec": np.array([0.1, 0.0, 0.0]), "R": np.eye(3),
                                                    "tvec": np.zeros(3)},  # fmt: skip
        "'tvec' is missing": {"rvec": np.zeros(3)},
        "'tvec' and 't' disagree": {"rvec": np.zeros(3), "tvec": np.zeros(3), "t": np.ones(3)},
        "'distortion_coefficients' has 6": {"distortion_coefficients": np.zeros(6)},
        "'camera_matrix' must have shape": {"camera_matrix": np.eye(4)},
        "not the keypoints' 1280x720": {},
    }
    for match, fields in bad.items():
        _write_opencv(p, **{"image_width": 1920, "image_height": 1080, "camera_matrix": K, **fields})
        with pytest.raises(MoconError, match=match):
            load_camera(p, image_size=(1280, 720))


def test_anipose_toml_cameras_by_name(tmp_path):
    cam, _ = _scene()
    other = Camera.look_at((-3.0, -1.0, 2.0), (0.0, 0.0, 1.0), 1280, 720)
    p = tmp_path / "calibration.toml"
    p.write_text(_toml_camera("cam_0", "left", cam, DIST5) + _toml_camera("cam_1", "right", other, [0.0] * 5)
                 + "[metadata]\nadjusted = false\nerror = 0.4\n")  # fmt: skip
    for spec in (f"{p}#left", f"{p}#cam_0"):
        cal = load_camera(spec)
        _same(cal.camera, cam)
        np.testing.assert_allclose(cal.distortion, DIST5)
    right = load_camera(f"{p}#right")
    _same(right.camera, other)
    assert not right.distorted and right.source.endswith("#right")
    with pytest.raises(MoconError, match="2 cameras.*left, right.*#NAME"):
        load_camera(p)
    with pytest.raises(MoconError, match="no camera 'middle'"):
        load_camera(f"{p}#middle")
    # Pose2Sim writes a fisheye flag per camera; a single-camera file needs no name
    p.write_text(_toml_camera("int_cam1_img", "cam1", cam, FISHEYE, fisheye=True))
    cal = load_camera(p)
    assert cal.fisheye and cal.distortion.size == 4
    for extra, match in (("skew = 0.0", "unknown field.*'skew'"), ("fisheye = 1", "'fisheye' must be true")):
        p.write_text(_toml_camera("cam", "cam", cam, DIST5) + extra + "\n")
        with pytest.raises(MoconError, match=match) as err:
            load_camera(p)
        assert f"{p}#cam" in str(err.value)
    p.write_text(_toml_camera("cam", "cam", cam, FISHEYE).replace("[cam]", "[cam]\nfisheye = true")
                 .replace("distortions = [", "distortions = [0.0, "))  # fmt: skip
    with pytest.raises(MoconError, match="'distortions' has 5 coefficients; the fisheye model"):
        load_camera(p)
    mm = Camera(K=cam.K, R=cam.R, t=cam.t * 1000.0, width=1920, height=1080)  # the board in millimetres
    p.write_text(_toml_camera("cam", "cam", mm, DIST5))
    with pytest.raises(MoconError, match="metres"):
        load_camera(p)


@pytest.mark.parametrize(("dist", "fisheye"), [(DIST5, False), (DIST8, False), (FISHEYE, True)])
def test_distortion_round_trip(tmp_path, dist, fisheye):
    """Project, distort with OpenCV, undistort in our loader: back on the pinhole projection."""
    cam, pts = _scene()
    rvec = cv2.Rodrigues(cam.R)[0]
    if fisheye:
        seen = cv2.fisheye.projectPoints(pts.reshape(-1, 1, 3), rvec, cam.t, cam.K, dist)[0].reshape(-1, 2)
    else:
        seen = cv2.projectPoints(pts, rvec, cam.t, cam.K, dist)[0].reshape(-1, 2)
    pinhole = cam.project(pts)
    assert np.abs(seen - pinhole).max() > 20.0  # the distortion is large enough to matter
    p = tmp_path / "calibration.toml"
    p.write_text(_toml_camera("cam_0", "cam", cam, dist, fisheye=fisheye))
    kp = np.concatenate([seen.reshape(12, 17, 2), np.ones((12, 17, 1))], axis=-1)
    kp[0, 3, 2] = 0.0  # a missing keypoint stays where it was
    track = KeypointTrack(kp, 30.0, 1920, 1080, source="kp")
    camera, undistorted = camera_for_track(p, track)
    _same(camera, cam)
    err = np.linalg.norm(undistorted.keypoints[..., :2].reshape(-1, 2) - pinhole, axis=-1)
    err[3] = 0.0
    assert err.max() < 1e-3, err.max()
    np.testing.assert_array_equal(undistorted.keypoints[0, 3], kp[0, 3])
    np.testing.assert_array_equal(undistorted.keypoints[..., 2], kp[..., 2])


def test_fit_command_reads_camera_files(tmp_path, capsys):
    """``mocon fit`` reads a camera through the loader: an unknown field stops it before the fit."""
    kp = tmp_path / "kp.json"
    write_kp_json(kp, KeypointTrack(np.ones((3, 17, 3)) * [100.0, 100.0, 1.0], 30.0, 1920, 1080))
    p = tmp_path / "calibration.toml"
    cam, _ = _scene()
    p.write_text(_toml_camera("cam_0", "a", cam, DIST5) + _toml_camera("cam_1", "b", cam, DIST5))
    assert main(["fit", str(kp), "-o", str(tmp_path / "ref.npz"), "--camera", str(p), "--quiet"]) == 2
    assert "2 cameras (a, b)" in capsys.readouterr().err
    small = tmp_path / "small.json"
    small.write_text(json.dumps({"width": 640, "height": 480, "K": K.tolist(), "R": cam.R.tolist(),
                                 "t": cam.t.tolist()}))  # fmt: skip
    assert main(["fit", str(kp), "-o", str(tmp_path / "ref.npz"), "--camera", str(small)]) == 2
    assert "640x480 is not the keypoints' 1920x1080" in capsys.readouterr().err
