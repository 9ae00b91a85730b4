"""Planted feet from 2D keypoints (mocon.kinematic.stance) and the fit's plant term."""

import math

import numpy as np
import torch

from mocon.eval.metrics import mpjpe
from mocon.formats.deepmimic import load_deepmimic
from mocon.kinematic import synthetic
from mocon.kinematic.camera import fov_focal
from mocon.kinematic.fit import FitConfig, fit, plant_term
from mocon.kinematic.scene import plane_mesh
from mocon.kinematic.stance import planted_feet
from test_kinematic_helpers import body_model

SETTINGS = {"max_speed": 1.0, "window": 0.33, "min_duration": 0.1, "min_confidence": 0.3}


def _still_person(frames: int = 30) -> np.ndarray:
    """COCO-17 keypoints of a person standing still: torso 100 px, ankles 200 px below the hips."""
    kp = np.zeros((frames, 17, 3))
    kp[..., 2] = 0.9
    kp[:, [5, 6], :2] = [[480, 300], [520, 300]]
    kp[:, [11, 12], :2] = [[485, 400], [515, 400]]
    kp[:, [15, 16], :2] = [[480, 600], [520, 600]]
    return kp


def test_a_still_foot_is_planted_and_a_moving_one_is_not():
    kp = _still_person()
    kp[:, 16, 0] += np.arange(30) * 10.0  # right ankle: 10 px per frame = 3 torso lengths per s at 30 fps
    planted = planted_feet(kp, 30.0, **SETTINGS)
    w = 5  # half the 0.33 s window: the ends have no speed
    assert planted[w:-w, 0].all() and not planted[:w, 0].any()
    assert not planted[:, 1].any()


def test_a_foot_unseen_or_briefly_still_is_not_planted():
    kp = _still_person()
    kp[10:14, 15, 2] = 0.0  # left ankle missed for 4 frames: no speed across them
    kp[:, 16, 0] += np.where(np.arange(30) < 15, np.arange(30), 15 + 3 * (np.arange(30) - 15)) * 10.0
    planted = planted_feet(kp, 30.0, **{**SETTINGS, "min_duration": 0.1})
    # speed needs the ankle at both ends of the 5-frame half windows: frames 14 and 19-24 have it, and
    # frame 14 alone is shorter than 0.1 s
    assert np.flatnonzero(planted[:, 0]).tolist() == list(range(19, 25))
    assert not planted[:, 1].any()


def test_the_walks_planted_feet_are_found_from_a_distant_camera():
    """The DeepMimic walk 15 m from a camera 4 m up (~165 px tall, 2 px noise): most frames called
    planted have the true ankle still, and about half of the truly still ones are found."""
    body = body_model()
    walk = synthetic.place_on_ground(load_deepmimic("walk", fps=30.0, body=body), body)
    joints = synthetic.pose(walk, body).joints.numpy()
    cam = synthetic.pitched_camera(joints, 15.0, -60.0, 4.0, 12.0, fov_focal(1280, 720))
    obs = synthetic.observe(walk, body, cam, noise_px=2.0, dropout=0.05, seed=0)
    planted = planted_feet(obs.keypoints, 30.0, **SETTINGS)
    ankles = joints[:, [7, 8]]
    speed = np.linalg.norm(np.gradient(ankles[..., :2], axis=0), axis=-1) * 30.0
    low = ankles[..., 2] < ankles[..., 2].min(axis=0) + 0.03
    still = (speed < 0.3) & low
    assert planted.sum() >= 0.4 * still.sum()
    assert (planted & still).sum() >= 0.8 * planted.sum()
    assert (speed[planted] < 1.5).all()  # nothing swinging is called planted


def test_plant_term_holds_planted_ankles_still_on_the_surface():
    ankles = torch.zeros(4, 2, 3, dtype=torch.float64)
    ankles[:, 0, 0] = torch.tensor([0.0, 0.1, 0.3, 0.6])  # left ankle steps 0.1, 0.2, 0.3 m
    heights = torch.tensor([[0.02, 0.5], [-0.01, 0.5], [0.0, 0.5], [0.03, 0.5]], dtype=torch.float64)
    planted = torch.tensor([[True, False], [True, False], [False, False], [True, False]])
    value = plant_term(ankles.requires_grad_(True), heights, planted)
    # the one planted pair (frames 0, 1) and the planted frames' heights; the swing foot is free
    assert torch.isclose(value, torch.tensor(0.1**2 + 0.02**2 + 0.01**2 + 0.03**2, dtype=torch.float64))
    value.backward()
    assert torch.allclose(ankles.grad[:, 0, 0], torch.tensor([-0.2, 0.2, 0.0, 0.0], dtype=torch.float64))
    assert (ankles.grad[:, 1] == 0).all()


def test_planted_feet_place_a_distant_fit():
    """The walk 15 m from a camera 4 m up: holding the feet seen planted still on the ground (the plant
    term, 1e5 in every stage) places the body nearer the truth in the world (the ray through a still
    ankle meets the ground in one point) and stills the fitted ankles where the true ones stand."""
    body = body_model()
    walk = synthetic.place_on_ground(load_deepmimic("walk", fps=30.0, body=body), body)
    truth = synthetic.pose(walk, body).joints.numpy()
    cam = synthetic.pitched_camera(truth, 15.0, -60.0, 4.0, 12.0, fov_focal(1280, 720))
    obs = synthetic.observe(walk, body, cam, noise_px=2.0, dropout=0.05, seed=0)
    speed = np.linalg.norm(np.diff(truth[:, [7, 8], :2], axis=0), axis=-1) * 30.0
    still = (speed < 0.2) & (truth[1:, [7, 8], 2] < truth[:, [7, 8], 2].min() + 0.03)
    world, glide = {}, {}
    for weight in (0.0, 1e5):
        cfg = FitConfig.default(sdf_resolution=64, plant_max_scale=math.inf)  # this view is 96 px/m
        for stage in cfg.stages:
            stage.plant = weight
        r = fit(obs.track(), cam, body, scene=plane_mesh(0.0), config=cfg, progress=False)
        joints = synthetic.pose(r.motion, body).joints.numpy()
        world[weight] = mpjpe(joints, truth, root=None)
        fitted = np.linalg.norm(np.diff(joints[:, [7, 8], :2], axis=0), axis=-1) * 30.0
        glide[weight] = float(np.median(fitted[still]))
        assert (weight > 0) == ("plant" in r.history[-1])
    assert world[1e5] < 0.85 * world[0.0], world
    assert glide[1e5] < 0.9 * glide[0.0], glide


def test_the_plant_term_acts_on_a_person_small_in_the_image_only():
    """fit.yaml's plant weights act below plant_max_scale px/m at the initial pelvis: on the walk 21 m
    from a street camera (f 960 px, ~46 px/m), not 15 m from a wider one (~96 px/m)."""
    body = body_model()
    walk = synthetic.place_on_ground(load_deepmimic("walk", fps=30.0, body=body), body)
    truth = synthetic.pose(walk, body).joints.numpy()
    for distance, height, pitch, focal, on in ((21.0, 6.0, 19.0, 960.0, True),
                                               (15.0, 4.0, 12.0, fov_focal(1280, 720), False)):  # fmt: skip
        cam = synthetic.pitched_camera(truth, distance, -60.0, height, pitch, focal)
        obs = synthetic.observe(walk, body, cam, noise_px=2.0, dropout=0.05, seed=0)
        cfg = FitConfig.default(iterations_scale=0.1, sdf_resolution=32, motion_prior="none")
        assert all(stage.plant > 0 for stage in cfg.stages) and 46 < cfg.plant_max_scale < 96
        r = fit(obs.track(), cam, body, scene=plane_mesh(0.0), config=cfg, progress=False)
        assert all(("plant" in h) == on for h in r.history), distance
