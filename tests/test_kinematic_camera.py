import json

import numpy as np
import pytest
import torch

from mocon.errors import MoconError
from mocon.kinematic.camera import DEFAULT_DIAGONAL_FOV_DEG, Camera, fov_focal


def test_look_at_projects_target_to_centre_and_up_is_up():
    cam = Camera.look_at((0.0, -4.0, 1.0), (0.0, 0.0, 1.0), 640, 480)
    uv = cam.project(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 2.0], [0.5, 0.0, 1.0]]))
    assert np.allclose(uv[0], (320, 240))
    assert uv[1, 1] < 240  # higher in the world is higher in the image
    assert uv[2, 0] > 320  # +X is to the right seen from -Y
    assert np.allclose(cam.center, (0, -4, 1))


def test_ground_axis_is_the_horizontal_viewing_direction():
    """A camera 2 m up looking down at a point 4 m away along +Y (and along +X) sees depth along the
    horizontal direction towards it; one looking straight down gives its image's up direction."""
    np.testing.assert_allclose(Camera.look_at((0.0, -4.0, 2.0), (0.0, 0.0, 0.5), 640, 480).ground_axis(),
                               (0.0, 1.0, 0.0), atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(Camera.look_at((-3.0, 1.0, 1.0), (1.0, 1.0, 1.0), 640, 480).ground_axis(),
                               (1.0, 0.0, 0.0), atol=1e-12)  # fmt: skip
    down = Camera(K=np.diag([500.0, 500.0, 1.0]), R=np.diag([1.0, -1.0, -1.0]), t=np.array([0.0, 0.0, 3.0]),
                  width=640, height=480)  # fmt: skip
    axis = down.ground_axis()
    assert axis[2] == 0.0 and np.linalg.norm(axis) == pytest.approx(1.0)
    assert down.project(np.array([[0.0, 0.0, 0.0], [*axis[:2], 0.0]]))[1, 1] < 240  # up in the image


def test_torch_and_numpy_projection_agree_and_back_project_inverts():
    cam = Camera.look_at((1.0, -3.0, 1.5), (0.0, 0.5, 0.8), 1280, 720)
    pts = np.random.default_rng(0).normal(size=(5, 7, 3)) * 0.5 + np.array([0, 0.5, 1.0])
    uv = cam.project(pts)
    uv_t = cam.project_torch(torch.as_tensor(pts))
    assert np.allclose(uv, uv_t.numpy())
    assert np.allclose(cam.back_project(uv, cam.depth(pts)), pts)


def test_default_intrinsics_from_size():
    cam = Camera.from_size(1920, 1080)
    assert cam.K[0, 0] == pytest.approx(np.hypot(1920, 1080))
    assert cam.K[0, 2] == 960 and cam.K[1, 2] == 540
    assert fov_focal(100, 0, 90.0) == pytest.approx(50.0)
    assert abs(DEFAULT_DIAGONAL_FOV_DEG - 53.13) < 0.01


def test_json_round_trip_and_missing_fields(tmp_path):
    cam = Camera.look_at((0.0, -4.0, 1.0), (0.0, 0.0, 1.0), 640, 480)
    p = tmp_path / "cam.json"
    cam.save(p)
    back = Camera.load(p)
    assert np.allclose(back.K, cam.K) and np.allclose(back.R, cam.R) and np.allclose(back.t, cam.t)
    data = json.loads(p.read_text())
    del data["K"]  # intrinsics from the image size
    p.write_text(json.dumps(data))
    assert Camera.load(p).K[0, 0] == pytest.approx(np.hypot(640, 480))
    del data["t"], data["width"]
    p.write_text(json.dumps(data))
    with pytest.raises(MoconError, match="'width'.*'t'|'t'.*'width'"):
        Camera.load(p)
    p.write_text("{not json")
    with pytest.raises(MoconError, match="JSON"):
        Camera.load(p)
    data = cam.to_dict()
    data["R"] = [[1, 0, 0], [0, 1, 0], [0, 0, 2]]
    with pytest.raises(MoconError, match="'R'"):
        Camera.from_dict(data)
