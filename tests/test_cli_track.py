import json

import numpy as np
import pytest

from mocon.body import load_body_model
from mocon.character import build_character
from mocon.cli import main
from mocon.control import tracker as tracker_mod
from mocon.motion import Motion
from mocon.sim import Simulator
from mocon.sim.state import state_to_pose


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    ch = build_character(load_body_model("free"))
    with Simulator(ch) as sim:
        s = sim.standing_state()
    poses, trans = state_to_pose(s, ch.rest_joints[0])
    t = 11
    rng = np.random.default_rng(0)
    poses = np.repeat(poses[None], t, 0)
    poses[:, 1:] += rng.normal(scale=0.01, size=(t, 23, 3))
    path = tmp_path_factory.mktemp("ref") / "ref.npz"
    Motion(poses, np.repeat(trans[None], t, 0), ch.shape, 30.0).save(path)
    return path


def _args(ref, out, *extra):
    return ["track", str(ref), "-o", str(out), "-n", "6", "-k", "2", "--threads", "1", *extra]


def test_track_writes_motion_diagnostics_and_summary(reference, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(_args(reference, out)) == 0
    m = Motion.load(out / "motion.npz")
    assert m.num_frames == 11 and m.contacts is not None
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success_rate"] == 1.0 and summary["num_samples"] == 6
    assert summary["passes"][0] in (1, 2)  # the first search's path, or the refinement's
    header = (out / "diagnostics.csv").read_text().splitlines()[0].split(",")
    assert {"frame", "loss", "best_loss", "L_tra_pose", "L_reproj", "contact_left"} <= set(header)
    with np.load(out / "diagnostics.npz") as d:
        assert d["loss"].shape == (11,)
    assert "success_rate=1.00" in capsys.readouterr().out


def test_track_quiet_shows_no_progress_bar(reference, tmp_path, capsys):
    assert main(_args(reference, tmp_path / "loud")) == 0
    err = capsys.readouterr().err
    assert "frame" in err  # tqdm's "track uniform trial 1/1: ... frame/s"
    assert "trial 1/1, refine 1" in err  # the tracked trial's refinement pass says so
    assert main(_args(reference, tmp_path / "quiet", "--quiet")) == 0
    captured = capsys.readouterr()
    assert "frame" not in captured.err and "success_rate=1.00" in captured.out


def test_track_resumes_after_an_interrupt(reference, tmp_path, monkeypatch):
    real_step = tracker_mod.Tracker.step
    calls = {"n": 0, "stop_at": None}

    def step(self, beam, t, rng, first=False):
        calls["n"] += 1
        if calls["n"] == calls["stop_at"]:
            raise KeyboardInterrupt
        return real_step(self, beam, t, rng, first)

    monkeypatch.setattr(tracker_mod.Tracker, "step", step)
    assert main(_args(reference, tmp_path / "full")) == 0
    full, n_full = Motion.load(tmp_path / "full" / "motion.npz"), calls["n"]

    out = tmp_path / "interrupted"
    calls.update(n=0, stop_at=8)
    assert main(_args(reference, out)) != 0  # typer turns the interrupt into "Aborted!"
    assert (out / "checkpoint" / "current.npz").is_file() and not (out / "motion.npz").exists()
    calls.update(n=0, stop_at=None)
    assert main(_args(reference, out)) == 0
    assert calls["n"] < n_full  # the checkpointed frames were not searched again
    np.testing.assert_allclose(Motion.load(out / "motion.npz").poses, full.poses)
    # finished: a rerun searches nothing
    calls.update(n=0)
    assert main(_args(reference, out)) == 0 and calls["n"] == 0
    # a run with other settings refuses the folder
    assert main(_args(reference, out, "--seed", "7")) == 2


def test_track_bad_inputs(reference, tmp_path, capsys):
    cam = tmp_path / "cam.json"
    cam.write_text(json.dumps({"width": 640, "height": 480, "t": [0, 0, 0]}))
    np.savez(tmp_path / "kp.npz", keypoints=np.ones((11, 17, 3)))
    assert (
        main(_args(reference, tmp_path / "o1", "--keypoints", str(tmp_path / "kp.npz"), "--camera", str(cam)))
        == 2
    )
    assert "missing field(s) 'R'" in capsys.readouterr().err
    cam.write_text(json.dumps({"width": 640, "height": 480, "R": np.eye(3).tolist(), "t": [0, 0, 0]}))
    np.savez(tmp_path / "kp.npz", keypoints=np.ones((4, 17, 3)))
    assert (
        main(_args(reference, tmp_path / "o2", "--keypoints", str(tmp_path / "kp.npz"), "--camera", str(cam)))
        == 2
    )
    assert "4 frames but the reference" in capsys.readouterr().err
    bad = tmp_path / "nan.npz"
    m = Motion.load(reference)
    with np.load(reference) as z:
        d = {k: z[k] for k in z.files}
    d["poses"] = d["poses"].copy()
    d["poses"][2, 5] = np.nan
    np.savez(bad, **d)
    assert m.num_frames == 11
    assert main(_args(bad, tmp_path / "o3")) == 2
    assert "not finite at frame 2" in capsys.readouterr().err
    assert main(_args(reference, tmp_path / "o4", "--sampler", "bogus")) == 2
    assert "unknown sampler" in capsys.readouterr().err


def test_track_runs_on_the_pybullet_backend(reference, tmp_path):
    out = tmp_path / "pb"
    code = main(["track", str(reference), "-o", str(out), "--sampler", "uniform", "-n", "8", "-k", "2",
                 "--sim", "pybullet", "--threads", "0"])  # fmt: skip
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frames_done"][0] >= 2
    phys = Motion.load(out / "motion.npz")
    assert np.isfinite(phys.poses).all() and phys.num_frames == summary["frames_done"][0]
    assert json.loads((out / "checkpoint" / "meta.json").read_text())["sim"] == "pybullet"


def test_track_low_passes_a_fitted_reference(reference, tmp_path):
    """With --keypoints the reference counts as fitted (mocon fit's output) and is low-passed by
    smooth_fitted_reference, as mocon capture low-passes its fits; --as-given and --fitted decide it."""
    from mocon import config

    cam = tmp_path / "cam.json"
    R = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # looking along +Y from (0, -5, 1)
    cam.write_text(json.dumps({"width": 640, "height": 480, "R": R.tolist(),
                               "t": (-R @ np.array([0.0, -5.0, 1.0])).tolist()}))  # fmt: skip
    kp = np.concatenate([np.full((11, 17, 2), 240.0), np.ones((11, 17, 1))], axis=-1)
    np.savez(tmp_path / "kp.npz", keypoints=kp)
    fitted = float(config.load("control")["smooth_fitted_reference"])
    assert fitted > 0.0 == float(config.load("control")["smooth_reference"])
    with_kp = ["--keypoints", str(tmp_path / "kp.npz"), "--camera", str(cam)]
    for name, extra, want in [("kp", with_kp, fitted), ("kp_as_given", [*with_kp, "--as-given"], 0.0),
                              ("plain", [], 0.0), ("plain_fitted", ["--fitted"], fitted)]:  # fmt: skip
        assert main(_args(reference, tmp_path / name, *extra)) == 0
        assert json.loads((tmp_path / name / "summary.json").read_text())["smooth_reference"] == want
