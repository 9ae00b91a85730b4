import json

import joblib
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mocon.body import load_body_model
from mocon.cli import main
from mocon.formats.deepmimic import load_deepmimic
from mocon.formats.keypoints import write_kp_json
from mocon.formats.retarget import Y_UP_TO_Z_UP
from mocon.kinematic.synthetic import observe, place_on_ground
from mocon.motion import Motion
from mocon.pipeline.capture import CaptureOptions, capture

FRAMES = 8


@pytest.fixture(scope="module")
def truth() -> Motion:
    body = load_body_model("free")
    return place_on_ground(load_deepmimic("walk", fps=30.0).slice(0, FRAMES), body)


def _small(**kw) -> CaptureOptions:
    return CaptureOptions(sampler="uniform", num_samples=40, num_saved=4, fit_iterations_scale=0.2,
                          motion_prior="none", progress=False, **kw)  # fmt: skip


def test_capture_keypoint_file_writes_every_output_and_resumes(tmp_path, truth):
    body = load_body_model("free")
    obs = observe(truth, body, seed=1)
    kp = tmp_path / "kp.json"
    write_kp_json(kp, obs.track())
    cam = tmp_path / "cam.json"
    obs.camera.save(cam)
    out = tmp_path / "out"
    res = capture(kp, out, _small(camera=cam), ground_truth=truth)
    for name in ("reference.npz", "physical.npz", "physical.bvh", "metrics.json", "video.mp4",
                 "report.html", "diagnostics.csv"):  # fmt: skip
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    phys = Motion.load(out / "physical.npz")
    assert phys.num_frames == res.physical.num_frames >= 2 and phys.fps == 30.0
    summary = json.loads((out / "metrics.json").read_text())
    # a trial out of restarts goes on from the reference (capture_max_resets): the motion covers it all
    assert summary["frames"] == summary["frames_reference"] == phys.num_frames
    assert summary["resets"] == res.resets and (summary["success_rate"] == 1.0) == (not res.resets)
    rows = summary["rows"]
    fitted, grounded = "kinematic reference, as fitted", "kinematic reference"
    assert set(rows) == {fitted, grounded, "physical (ours)", "ground truth"}
    assert rows["ground truth"]["mpjpe"] == pytest.approx(0.0, abs=1e-6)
    assert 0 < rows[grounded]["mpjpe"] < 400 and 0 < rows[fitted]["mpjpe"] < 400
    # root-relative MPJPE does not see the grounding's vertical lift; the foot heights do
    assert rows[fitted]["mpjpe"] == pytest.approx(rows[grounded]["mpjpe"], abs=1e-6)
    html = (out / "report.html").read_text()
    assert "video.mp4" in html and "<table" in html
    # a rerun resumes: the finished reference and trial are reused, not recomputed
    stamp = (out / "reference.npz").stat().st_mtime_ns
    again = capture(kp, out, _small(camera=cam, render=False), ground_truth=truth)
    assert (out / "reference.npz").stat().st_mtime_ns == stamp
    np.testing.assert_array_equal(again.physical.poses, res.physical.poses)


def test_capture_fits_the_frames_the_person_is_seen_in_and_the_overlay_starts_there(tmp_path, truth, capsys):
    """A video whose first frames do not show the person: capture fits from the first frame they are
    seen in, and the overlay's video panel starts at that frame (frame k of the test video is grey
    level 25 k)."""
    from mocon.viz.render import read_video, write_mp4

    body = load_body_model("free")
    obs = observe(truth, body, seed=1)
    track = obs.track()
    track.keypoints[:2, :, 2] = 0.0  # not yet in view
    out = tmp_path / "out"
    out.mkdir()
    write_kp_json(out / "keypoints.json", track)  # the detector's output, as a resumed capture finds it
    video = tmp_path / "clip.mp4"
    write_mp4(video, [np.full((track.height, track.width, 3), 25 * k, np.uint8) for k in range(FRAMES)], 30.0)
    cam = tmp_path / "cam.json"
    obs.camera.save(cam)
    res = capture(video, out, _small(camera=cam))
    assert "seen in frames 2-7 of 8" in capsys.readouterr().err
    assert res.reference.num_frames == FRAMES - 2
    first = next(read_video(out / "video.mp4"))
    assert abs(float(np.median(first[-20:, :20])) - 50.0) < 8.0  # the video panel's corner: frame 2


def test_capture_wham_pickle_through_the_cli(tmp_path, truth):
    # the clip as WHAM would write it: SMPL axis-angles in a Y-up world
    poses = truth.poses.copy()
    to_y_up = Rotation.from_matrix(Y_UP_TO_Z_UP.T)
    poses[:, 0] = (to_y_up * Rotation.from_rotvec(poses[:, 0])).as_rotvec()
    wham = {0: {"pose_world": poses.reshape(FRAMES, 72), "trans_world": truth.trans @ Y_UP_TO_Z_UP,
                "betas": np.zeros((FRAMES, 10)), "frame_ids": np.arange(FRAMES)}}  # fmt: skip
    path = tmp_path / "wham_output.pkl"
    joblib.dump(wham, path)
    out = tmp_path / "out"
    code = main(["capture", str(path), "-o", str(out), "--sampler", "uniform", "-n", "40", "-k", "4",
                 "--no-render", "--quiet", "--fps", "30"])  # fmt: skip
    assert code == 0
    ref = Motion.load(out / "reference.npz")
    assert ref.num_frames == FRAMES and ref.body_model == "free"
    # same rotations as the clip (the world change is undone), set on the ground
    got, want = (Rotation.from_rotvec(m.poses[:, 0]).as_matrix() for m in (ref, truth))
    np.testing.assert_allclose(got, want, atol=1e-9)
    assert Motion.load(out / "physical.npz").num_frames >= 2


def test_capture_bad_input_is_a_clear_error(tmp_path, capsys):
    code = main(["capture", str(tmp_path / "nope.mp4"), "-o", str(tmp_path / "out"), "--quiet"])
    assert code == 2
    assert "nope.mp4: no such file" in capsys.readouterr().err


def test_capture_names_a_missing_motion_prior(tmp_path, capsys):
    """``--motion-prior`` is checked before anything runs, as in ``mocon fit``."""
    kp = tmp_path / "kp.json"
    kp.write_text("[]")
    code = main(["capture", str(kp), "-o", str(tmp_path / "out"), "--motion-prior", str(tmp_path / "no.pt"),
                 "--quiet"])  # fmt: skip
    assert code == 2
    assert f"--motion-prior {tmp_path / 'no.pt'}: no such weights file" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
