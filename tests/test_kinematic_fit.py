"""The fit on synthetic observations of a DeepMimic walk (short clips, few iterations)."""

import copy
import json

import numpy as np
import pytest
import torch

from mocon import config as mconfig
from mocon.cli import main
from mocon.errors import MoconError
from mocon.eval.metrics import foot_height_error, ground_penetration, mpjpe, pa_mpjpe
from mocon.formats.deepmimic import load_deepmimic
from mocon.kinematic import synthetic
from mocon.kinematic.fit import FitConfig, fit, foot_points, sole_corners, support_term
from mocon.kinematic.scene import Stairs, plane_mesh, terrain_height, terrain_mesh
from mocon.motion import Motion
from test_kinematic_helpers import body_model, clip

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def body():
    return body_model()


@pytest.fixture(scope="module")
def walk_obs(body):
    m = synthetic.place_on_ground(clip("walk", 30), body)
    return synthetic.observe(m, body, noise_px=2.0, dropout=0.05, seed=1)


def test_synthetic_observation_has_noise_and_dropouts(body, walk_obs):
    kp = walk_obs.keypoints
    assert kp.shape == (30, 17, 3)
    assert ((kp[..., 2] == 0) == (kp[..., :2] == 0).all(-1)).all()
    assert 0 < (kp[..., 2] == 0).mean() < 0.2
    clean = walk_obs.camera.project(walk_obs.keypoints3d)
    seen = kp[..., 2] > 0
    err = np.linalg.norm(kp[..., :2] - clean, axis=-1)[seen]
    assert 1.0 < err.mean() < 4.0


@pytest.mark.parametrize("prior", ["default", "none"])  # latent motion prior / pose-space prior
def test_fit_beats_its_initialisation(body, walk_obs, prior):
    cfg = FitConfig.default(iterations_scale=0.5)
    res = fit(walk_obs, walk_obs.camera, body, config=cfg, progress=False, motion_prior=prior)
    ji = synthetic.pose(res.init, body).joints.numpy()
    jf = synthetic.pose(res.motion, body).joints.numpy()
    gt = walk_obs.joints
    assert mpjpe(jf, gt) < 0.75 * mpjpe(ji, gt)
    assert pa_mpjpe(jf, gt) < 0.75 * pa_mpjpe(ji, gt)
    assert res.history[-1]["data"] < res.history[0]["data"]
    assert len(res.history) == 4 and res.motion.num_frames == 30


@pytest.fixture(scope="module")
def stairs_walk(body):
    # The simulator's stairs (mocon.sim.terrain.Stairs, one source of truth): three 0.15 m steps with
    # 0.8 m treads climbing along +Y; the walk (along +X) on the top tread, 0.45 m above the floor.
    st = Stairs(height=0.15, depth=0.8, count=3, width=3.0, origin=(0.0, 0.0, 0.0), yaw=np.pi / 2)
    height = terrain_height(st)
    m = clip("walk", 30)
    m = synthetic.place_on_ground(m, body, height, offset=(-m.trans[:, 0].mean(), 2.0 - m.trans[:, 1].mean()))
    assert np.allclose(height(m.trans[:, 0], m.trans[:, 1]), 0.45)
    return st, height, synthetic.observe(m, body, noise_px=2.0, dropout=0.05)


@pytest.mark.parametrize("prior", ["default", "none"])  # latent motion prior / pose-space prior
def test_scene_terms_lower_foot_height_error_and_penetration_on_stairs(body, stairs_walk, prior):
    """The stage-4 interaction term and the penetration term against a fit without any scene term."""
    st, height, obs = stairs_walk
    scores = {}
    for with_scene in (False, True):
        cfg = FitConfig.default(sdf_resolution=64)
        for stage in cfg.stages:
            stage.penetration *= with_scene
        r = fit(
            obs,
            obs.camera,
            body,
            scene=terrain_mesh(st),
            config=cfg,
            progress=False,
            interaction=with_scene,
            motion_prior=prior,
        )
        out = synthetic.pose(r.motion, body)
        sole = foot_points(body, out, torch.as_tensor(r.motion.shape), cfg).numpy()
        j = out.joints.numpy()
        scores[with_scene] = (foot_height_error(j, obs.joints), ground_penetration(sole, height))
    print(prior, scores)
    # Measured (e_fz / penetration mm, no scene term -> both). Pose-space prior: 25.4 / 14.7 -> 15.5 / 0.4
    # (penetration term alone: 13.5 / 0.0; interaction alone, before the penetration term: 16.0 / 0.3).
    # Latent motion prior with the stage-4 leg pose residual (config/fit.yaml), shipped weights (trained
    # with the real captures, latent_prior_scale 0.3): 23.3 / 0.3 -> 13.0 / 0.7, no penetration to lower
    # (the previous weights: 23.6 / 2.1 -> 21.1 / 1.1); without the residual the interaction term dragged
    # the swing foot down through the decoder (previous weights: 18.7 / 0.1 -> 25.2 / 2.4).
    if prior == "none":
        assert scores[True][1] < 0.3 * scores[False][1]
    else:
        assert scores[True][1] < 1.0  # mm: the terms leave no foot point in the tread
    assert scores[True][0] < scores[False][0] - 4.0


def test_no_foot_ends_below_the_floor_on_a_jump(body):
    """The crouch and take-off of DeepMimic's jump seen by a virtual camera (2 px noise): without the
    penetration term the fit sinks the feet into the floor (the depth of a monocular view trades against
    height; the motion model pitches a planted foot ~18 deg heel-down, so the foot boxes' bottom corners
    go 7.7 cm under, the sole points 8.6 mm); with it, in stages 1-4 and the floor stage, no foot point
    (sole points and box corners) ends more than 1 cm under the surface (2.6 mm; the corners 3.2 cm
    without the floor stage)."""
    jump = load_deepmimic("jump", fps=30.0, body=body).slice(0, 30)
    obs = synthetic.observe(synthetic.place_on_ground(jump, body), body, noise_px=2.0, dropout=0.05)
    deepest = {}
    for on in (False, True):
        cfg = FitConfig.default(sdf_resolution=32)
        assert cfg.stages[-1].floor
        for stage in cfg.stages:
            stage.penetration *= on
        r = fit(obs, obs.camera, body, scene=plane_mesh(0.0), config=cfg, progress=False)
        out = synthetic.pose(r.motion, body)
        shape = torch.as_tensor(r.motion.shape)
        sole = foot_points(body, out, shape, cfg).numpy()
        box = sole_corners(body, out, shape).numpy()
        deepest[on] = (-float(sole[..., 2].min()), -float(box[..., 2].min()))
        assert on or "penetration" not in r.history[-1]
    (sole_off, box_off), (sole_on, box_on) = deepest[False], deepest[True]
    assert sole_off > 0.005 and box_off > 0.03, deepest
    assert sole_on < 0.01 and box_on < 0.01, deepest


def test_a_distant_person_is_held_to_the_keypoints_as_a_near_one(body):
    """The walk 15 m from a camera 4 m up, 12 deg down (98 px/m at the person, a third of the walk_obs
    view's 325): with the residuals in pixels the keypoints weighed a tenth as much against the
    smoothness, contact and prior terms and the fit walked crouched (knees 0.75 rad on average against
    the truth's 0.50, MPJPE 72.9 mm); rescaled to the image scale the weights were set at (fit.yaml
    image_scale), 0.55 rad and 51.7 mm."""
    walk = synthetic.place_on_ground(load_deepmimic("walk", fps=30.0, body=body), body)
    truth = synthetic.pose(walk, body).joints.numpy()
    cam = synthetic.pitched_camera(truth, 15.0, -60.0, 4.0, 12.0)
    assert 90.0 < cam.pixels_per_metre(truth[:, 0]).mean() < 110.0
    obs = synthetic.observe(walk, body, cam, noise_px=2.0, dropout=0.05, seed=0)
    r = fit(obs.track(), cam, body, scene=plane_mesh(0.0), config=FitConfig.default(sdf_resolution=64),
            progress=False)  # fmt: skip
    knees = lambda m: float(np.linalg.norm(m.poses[:, [4, 5]], axis=-1).mean())  # noqa: E731
    assert abs(knees(r.motion) - knees(walk)) < 0.15
    assert mpjpe(synthetic.pose(r.motion, body).joints.numpy(), truth) < 60.0  # mm


def test_support_term_pulls_a_float_and_leaves_a_short_flight():
    t = lambda *h: torch.tensor(h, dtype=torch.float64)  # noqa: E731
    assert float(support_term(t(*[0.3] * 10), 2)) == pytest.approx(10 * 0.09)
    assert float(support_term(t(0, 0, 0, 0.2, 0.2, 0, 0, 0), 2)) == 0.0  # shorter than the window
    assert float(support_term(t(0, 0, 0, *[0.2] * 7, 0, 0, 0), 2)) == pytest.approx(3 * 0.04)
    assert float(support_term(t(-0.1, -0.2), 1)) == 0.0  # below the surface: the penetration term's
    h = t(*[0.3] * 6).requires_grad_(True)
    support_term(h, 0).backward()
    assert torch.allclose(h.grad, torch.full((6,), 0.6, dtype=torch.float64))


def test_a_distant_person_stands_on_the_ground(body):
    """A walk 21 m from a camera 6 m up, 19 deg down (vtest.avi's street view: the person ~65 px high,
    3 px noise): the robust contact term lets go of feet more than a few sigma up, and the fit stood the
    body ~1 m nearer along the rays at the right size, its lower toe a median 0.33 m above the floor;
    with the support term (the lowest sole point on the floor within every 0.4 s, weight 1e5) 0.08 m,
    the world MPJPE 1028 -> 301 mm."""
    walk = synthetic.place_on_ground(load_deepmimic("walk", fps=30.0, body=body), body)
    truth = synthetic.pose(walk, body).joints.numpy()
    cam = synthetic.pitched_camera(truth, 21.0, -60.0, 6.0, 19.0, 960.0)
    obs = synthetic.observe(walk, body, cam, noise_px=3.0, dropout=0.05, seed=0)
    toe, world = {}, {}
    for on in (False, True):
        cfg = FitConfig.default(sdf_resolution=32)
        for stage in cfg.stages:
            stage.support = 1e5 * on  # off by default (fit.yaml: the physical motion gains nowhere)
            stage.plant = 0.0  # the support term alone (the plant term grounds a person this far too)
        r = fit(obs.track(), cam, body, scene=plane_mesh(0.0), config=cfg, progress=False)
        joints = synthetic.pose(r.motion, body).joints.numpy()
        toe[on] = float(np.median(joints[:, [10, 11], 2].min(axis=1)))
        world[on] = mpjpe(joints, truth, root=None)
        assert on == ("support" in r.history[-1])
    assert toe[False] > 0.25 and toe[True] < 0.12, toe
    assert world[True] < 0.45 * world[False], world


def test_bad_keypoints_raise(body, walk_obs):
    cfg = FitConfig.default(iterations_scale=0.1)
    with pytest.raises(MoconError, match="20 frames, expected 30"):
        fit(walk_obs.keypoints[:20], walk_obs.camera, body, config=cfg, num_frames=30, progress=False)
    zero = walk_obs.keypoints.copy()
    zero[..., 2] = 0.0
    with pytest.raises(MoconError, match="confidences are zero"):
        fit(zero, walk_obs.camera, body, config=cfg, progress=False)
    with pytest.raises(MoconError, match=r"\(T, 17, 3\)"):
        fit(walk_obs.keypoints[:, :12], walk_obs.camera, body, config=cfg, progress=False)
    nan = walk_obs.keypoints.copy()
    nan[7, 3, 0] = np.nan
    with pytest.raises(MoconError, match="frame 7"):
        fit(nan, walk_obs.camera, body, config=cfg, progress=False)


def test_cli_fit_writes_a_motion_and_nothing_on_bad_input(tmp_path, walk_obs, capsys):
    kp_path = tmp_path / "kp.npz"
    np.savez(kp_path, keypoints=walk_obs.keypoints, fps=30.0)
    cam_path = tmp_path / "cam.json"
    walk_obs.camera.save(cam_path)
    out = tmp_path / "ref.npz"
    args = ["fit", str(kp_path), "--camera", str(cam_path), "-o", str(out), "--quiet"]
    assert main(args + ["--iterations-scale", "0.1", "--sdf-resolution", "32"]) == 0
    m = Motion.load(out)
    assert m.num_frames == 30 and m.fps == 30.0 and m.body_model == "free"
    fast = ["--iterations-scale", "0.1", "--no-scene", "--motion-prior", "none"]
    assert main(args[:-1] + ["--quiet"] + fast) == 0
    assert main(args + ["--motion-prior", str(tmp_path / "missing.pt")]) == 2
    assert "no such weights file" in capsys.readouterr().err

    bad_cam = tmp_path / "bad_cam.json"
    data = json.loads(cam_path.read_text())
    del data["R"]
    bad_cam.write_text(json.dumps(data))
    out2 = tmp_path / "ref2.npz"
    assert main(["fit", str(kp_path), "--camera", str(bad_cam), "-o", str(out2), "--quiet"]) == 2
    assert "missing field(s) 'R'" in capsys.readouterr().err
    assert main(args[:-3] + ["-o", str(out2), "--frames", "40", "--quiet"]) == 2
    assert "expected 40" in capsys.readouterr().err
    assert not out2.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".ref")]


def test_scene_sdf_is_rebuilt_only_when_the_feet_leave_its_box(body, walk_obs, monkeypatch):
    from mocon.kinematic import fit as fit_module

    builds = []
    build = fit_module.scene_sdf_for
    monkeypatch.setattr(fit_module, "scene_sdf_for", lambda *a: builds.append(1) or build(*a))
    counts = {}
    for margin in (0.6, 0.0):  # a box with no margin around the initial feet is soon left
        builds.clear()
        cfg = FitConfig.default(iterations_scale=0.1, sdf_resolution=8, sdf_margin=margin)
        fit(walk_obs, walk_obs.camera, body, scene=plane_mesh(0.0), config=cfg, progress=False,
            motion_prior="none")  # fmt: skip
        counts[margin] = len(builds)
    assert counts[0.6] == 1 and counts[0.0] >= 2, counts


def test_skating_term_holds_the_fitted_stance_foot_still(body, walk_obs):
    """Where the true foot is planted, the fitted foot's sole point jitters with the monocular depth of
    the body unless the stage-4 skating term holds it (measured: 0.75 -> 0.34 m/s mean speed over the
    48 planted frames; with half the iterations, unconverged, 0.91 -> 0.75)."""
    m = synthetic.place_on_ground(clip("walk", 30), body)
    truth = foot_points(body, synthetic.pose(m, body), torch.as_tensor(m.shape), FitConfig.default()).numpy()
    step = lambda p: np.linalg.norm(np.diff(p[..., :2], axis=0), axis=-1) * 30.0  # noqa: E731
    planted = (step(truth) < 0.15) & (truth[1:, :, 2] < 0.02)
    speed = {}
    for on in (False, True):
        cfg = FitConfig.default(sdf_resolution=32)
        for stage in cfg.stages:
            stage.skate *= on
        r = fit(walk_obs, walk_obs.camera, body, scene=plane_mesh(0.0), config=cfg, progress=False)
        sole = foot_points(body, synthetic.pose(r.motion, body), torch.as_tensor(r.motion.shape), cfg)
        speed[on] = float(step(sole.numpy())[planted].mean())
        assert on == ("skate" in r.history[-1])
    assert planted.sum() > 20 and speed[True] < 0.6 * speed[False], speed


def test_a_stage_weight_that_is_not_a_number_is_named():
    data = copy.deepcopy(mconfig.load("fit"))  # the loaded config is cached: never mutate it
    data["stages"][-1]["penetration"] = "1.0e7"  # what YAML makes of 1.0e7 (no sign in the exponent)
    with pytest.raises(MoconError, match="stage 'floor' penetration must be a number, got '1.0e7'"):
        FitConfig.from_dict(data)


@pytest.mark.parametrize("bad", [-1.0, "325", float("nan")])
def test_a_bad_image_scale_is_named(bad):
    data = copy.deepcopy(mconfig.load("fit"))  # the loaded config is cached: never mutate it
    data["data"]["image_scale"] = bad
    with pytest.raises(MoconError, match="data.image_scale must be a number >= 0"):
        FitConfig.from_dict(data)


def test_a_bad_image_scale_given_in_code_is_named_too():
    with pytest.raises(MoconError, match="data.image_scale must be a number >= 0"):
        FitConfig.default(image_scale=-1.0)
    with pytest.raises(MoconError, match="unknown option 'torch_dtype'"):
        FitConfig.default(torch_dtype="float32")
