"""Rendered MP4s (software OpenGL: MUJOCO_GL=egl with libegl1 + libgl1-mesa-dri, or osmesa)."""

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from mocon.errors import MoconError
from mocon.formats.deepmimic import load_deepmimic
from mocon.kinematic.camera import Camera
from mocon.kinematic.synthetic import place_on_ground
from mocon.sim.mjcf import character_mjcf
from mocon.viz import render

W, H = 160, 120  # one 3D panel


@pytest.fixture(scope="module")
def walk(body):
    return place_on_ground(load_deepmimic("walk").slice(0, 6), body)


def _blue(img: np.ndarray) -> np.ndarray:
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (b > r + 50) & (b > g + 15)


def _orange(img: np.ndarray) -> np.ndarray:
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r > b + 60) & (r > g + 20)


def test_side_by_side_mp4_has_the_frames_and_both_characters(tmp_path, char, walk):
    phys = replace(walk, trans=walk.trans + [0.15, 0.0, 0.0])
    out = tmp_path / "render.mp4"
    res = render.render_side_by_side(char, walk, phys, out, width=W, height=H, progress=False)
    assert (res.frames, res.width, res.height, res.fps) == (6, 2 * W, H, 30.0)
    info = render.video_info(out)
    assert (info.frames, info.width, info.height) == (6, 2 * W, H) and info.fps == pytest.approx(30.0)
    frames = np.stack(list(render.read_video(out)))
    assert frames.shape == (6, H, 2 * W, 3)
    assert frames.reshape(6, -1).std(axis=1).min() > 20  # not blank
    left, right = frames[:, :, :W], frames[:, :, W:]
    for f in range(6):  # blue reference on the left; orange physical (with a bluish ghost) on the right
        assert _blue(left[f]).sum() > 100 and _orange(left[f]).sum() < 10
        assert _orange(right[f]).sum() > 100
    assert not list(tmp_path.glob(".render.*"))  # no temporary left behind


def test_frame_rate_and_lengths(char, walk):
    slow = walk.resample(15.0)  # 3 frames at 15 fps
    frames, n, size = render.render_frames(char, walk, slow, width=W, height=H, labels=False)
    assert n == 6 and size == (2 * W, H)  # the shorter physical motion holds its last frame
    assert len(list(frames)) == 6
    frames, n, _ = render.render_frames(char, walk, walk, fps=15.0, width=W, height=H, max_frames=2)
    assert n == 2 and len(list(frames)) == 2


def test_a_physical_motion_that_ended_early_is_labelled_so():
    """A failed track is shorter than the reference: past its end the physical panel says when it ended
    instead of counting time on a frozen pose."""
    assert render.physical_label(2, 26, 30.0) == "physical   0.07 s"
    assert render.physical_label(25, 26, 30.0) == "physical   0.83 s"
    assert render.physical_label(26, 26, 30.0) == "physical  track ended at 0.83 s"
    assert render.physical_label(72, 26, 30.0) == "physical  track ended at 0.83 s"
    # a capture that went on from the reference at frame 16 says so for half a second
    assert render.physical_label(15, 52, 30.0, [16]) == "physical   0.50 s"
    reset = "physical   0.53 s  reset onto the reference at 0.53 s"
    assert render.physical_label(16, 52, 30.0, [16]) == reset
    assert render.physical_label(30, 52, 30.0, [16]).endswith("reset onto the reference at 0.53 s")
    assert render.physical_label(31, 52, 30.0, [16]) == "physical   1.03 s"


def test_video_overlay_through_the_capture_camera(tmp_path, char, walk):
    cam = Camera.look_at((0.6, -3.5, 1.0), (walk.trans[0, 0], walk.trans[0, 1], 0.8), 240, 180)
    video = np.full((4, 180, 240, 3), 200, np.uint8)
    video[:, :, :120] = (40, 160, 40)  # a green half, to see the blend keeps the picture
    out = tmp_path / "overlay.mp4"
    res = render.render_side_by_side(
        char, walk, walk, out, video_frames=video, camera=cam, width=W, height=H, labels=False, progress=False
    )
    vid_w = 160  # 120 px high at 240:180
    assert res.frames == 4 and (res.width, res.height) == (vid_w + 2 * W, H)
    frame = next(render.read_video(out))
    panel = frame[:, :vid_w]
    char_px = _orange(panel)
    assert char_px.sum() > 150
    # where the character is drawn is where the camera projects it
    m = mujoco.MjModel.from_xml_string(character_mjcf(char))
    d = mujoco.MjData(m)
    d.qpos[:] = render.motion_qpos(walk, char, m)[0]
    mujoco.mj_kinematics(m, d)
    u, v = cam.project(d.xpos[m.body("pelvis").id]) * (vid_w / 240)
    ys, xs = np.nonzero(char_px)
    assert abs(xs.mean() - u) < 12 and abs(v - ys.min()) > 10 and ys.min() < v < ys.max()
    # away from the character the video frame is kept (lossy codec: a few levels off)
    assert np.abs(panel[2:10, 2:10].astype(int) - (40, 160, 40)).max() < 16
    assert np.abs(panel[2:10, -10:-2].astype(int) - 200).max() < 16
    # physical = reference: the ghost hides inside the physical body, which stays orange
    assert _orange(frame[:, vid_w + W :]).sum() > 100 and _blue(frame[:, vid_w + W :]).sum() < 30


def test_pinhole_camera_frustum_matches_projection(char):
    """Off-centre principal point, unequal focal lengths: unoccluded spheres land where
    Camera.project puts their centres (sub-pixel; segmentation pass)."""
    render.ensure_gl()
    K = np.array([[300.0, 0.0, 130.0], [0.0, 320.0, 110.0], [0.0, 0.0, 1.0]])
    base = Camera.look_at((1.0, -3.0, 1.0), (0.0, 0.0, 0.8), 300, 200)
    cam = Camera(K=K, R=base.R, t=base.t, width=300, height=200)
    model = render._render_model(char, None, 300, 200, antialias=False)
    scene = render._Scene(model, shadows=False)
    try:
        mujoco.mj_forward(model, scene.phys)
        r = scene.renderer(300, 200)
        r.update_scene(scene.phys, -1, scene.opt)
        render._gl_camera_from_pinhole(r.scene, cam, 300, 200)
        r.enable_segmentation_rendering()
        seg = r.render()
    finally:
        scene.close()
    checked = 0
    for name in ("pelvis", "left_wrist", "right_wrist"):  # spheres in view
        g = model.geom(name).id
        ys, xs = np.nonzero((seg[..., 0] == g) & (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)))
        assert xs.size > 30, name
        u, v = cam.project(scene.phys.geom_xpos[g])
        assert abs(xs.mean() + 0.5 - u) < 1.5 and abs(ys.mean() + 0.5 - v) < 1.5, name
        checked += 1
    assert checked == 3


def test_write_mp4_is_atomic_and_checks_frames(tmp_path):
    out = tmp_path / "v.mp4"
    out.write_bytes(b"old")

    def failing():
        yield np.zeros((16, 16, 3), np.uint8)
        raise RuntimeError("renderer died")

    with pytest.raises(RuntimeError):
        render.write_mp4(out, failing(), 30.0)
    assert out.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]
    with pytest.raises(MoconError, match="even"):
        render.write_mp4(out, [np.zeros((15, 16, 3), np.uint8)], 30.0)
    with pytest.raises(MoconError, match="no frames"):
        render.write_mp4(out, [], 30.0)
    with pytest.raises(MoconError, match="frame 1"):
        render.write_mp4(out, [np.zeros((16, 16, 3), np.uint8), np.zeros((16, 18, 3), np.uint8)], 30.0)
    assert out.read_bytes() == b"old"
    frames = [np.full((16, 24, 3), 10 * i, np.uint8) for i in range(5)]
    assert render.write_mp4(out, frames, 24.0) == 5
    assert render.video_info(out) == render.VideoInfo(5, 24, 16, 24.0)
    with pytest.raises(MoconError, match="no such file"):
        render.video_info(tmp_path / "missing.mp4")
    (tmp_path / "bad.mp4").write_bytes(b"not a video")
    with pytest.raises(MoconError, match="not a readable video"):
        render.video_info(tmp_path / "bad.mp4")


def test_smooth_track():
    t = np.arange(30.0)
    pts = np.stack([t, np.zeros(30), np.ones(30)], axis=1)
    s = render.smooth_track(pts, fps=30.0, window_s=0.3)
    np.testing.assert_allclose(s[5:-5], pts[5:-5], atol=1e-12)  # a straight line stays
    assert s.shape == pts.shape and s[0, 0] > 0  # edges padded with the end value
    noisy = pts + np.random.default_rng(0).normal(scale=0.1, size=pts.shape)
    assert np.diff(render.smooth_track(noisy, 30.0, 1.0)[:, 2]).std() < np.diff(noisy[:, 2]).std() / 3


def test_video_frames_matched_by_time(tmp_path, char, walk):
    """A 15 fps video under a 30 fps render: each video frame is shown twice; the render stops when
    the video ends."""
    video = np.stack([np.full((60, 80, 3), 40 * k, np.uint8) for k in range(3)])  # 3 frames = 0.2 s
    cam = Camera.default_for_image(80, 60)
    frames, n, _ = render.render_frames(
        char, walk, walk, video_frames=video, camera=cam, video_fps=15.0, width=W, height=H, labels=False
    )
    out = list(frames)
    assert n == len(out) == 5  # t = 0 .. 4/30 s: video frames 0, 0, 1, 1, 2
    corner = [int(f[2, 2, 0]) for f in out]
    assert corner == [0, 0, 40, 40, 80]
    # the same from a 15 fps file: its frame rate comes from the file (lossy: a few levels off)
    render.write_mp4(tmp_path / "in.mp4", video, 15.0)
    frames, n, _ = render.render_frames(
        char, walk, walk, video_frames=tmp_path / "in.mp4", camera=cam, width=W, height=H, labels=False
    )
    corner = np.array([int(f[2, 2, 0]) for f in frames])
    assert n == 5 and np.abs(corner - [0, 0, 40, 40, 80]).max() < 8
