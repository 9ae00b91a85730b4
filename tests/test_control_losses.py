import numpy as np
import pytest

from mocon import config
from mocon.body.skeleton import END_EFFECTORS
from mocon.control.losses import (
    TERMS,
    Features,
    loss_ban,
    loss_reproj,
    loss_sam,
    loss_slide,
    loss_terms,
    loss_tra,
    rotation_distance_sq,
    weights_from,
)
from mocon.errors import MoconError
from mocon.kinematic.camera import Camera


def _features(c: int = 4, seed: int = 0) -> Features:
    rng = np.random.default_rng(seed)
    return Features(
        rot=rng.normal(scale=0.4, size=(c, 18, 3)),
        ang_vel=rng.normal(size=(c, 18, 3)),
        joints=rng.normal(size=(c, 24, 3)),
        joint_vel=rng.normal(size=(c, 24, 3)),
        com=rng.normal(size=(c, 3)),
        com_vel=rng.normal(size=(c, 3)),
        ang_mom=rng.normal(size=(c, 3)),
        keypoints=rng.normal(size=(c, 17, 3)) + np.array([0.0, 0.0, 4.0]),
    )


def test_all_terms_zero_on_identical_input():
    f = _features(3)
    ref = f[0]  # (18, 3) etc.: no leading axis
    sim = f[np.array([0, 0, 0])]
    cam = Camera.from_size(640, 480)
    kp2 = cam.project(ref.keypoints)
    terms = loss_terms(sim, ref, kp2, np.ones(17), cam)
    assert set(terms) == set(TERMS)
    for name, v in terms.items():
        assert v.shape == (3,)
        np.testing.assert_allclose(v, 0.0, atol=1e-10, err_msg=name)


def test_tra_hand_computed():
    ref = _features(1)[0]
    sim = _features(1)[np.array([0])]
    sim.joints = sim.joints.copy()
    sim.joints[0, 5] += [0.3, 0.0, 0.4]  # one joint moved by 0.5 m
    sim.rot = sim.rot.copy()
    sim.rot[0, 0] = 0.0
    ref.rot = ref.rot.copy()
    ref.rot[0] = [0.0, 0.0, 0.2]  # root differs by 0.2 rad about z
    pose, joints, root = loss_tra(sim, ref)
    np.testing.assert_allclose(joints, [0.25])
    np.testing.assert_allclose(root, [0.0], atol=1e-12)
    np.testing.assert_allclose(pose, [0.04], rtol=1e-9)


def test_tra_splits_pose_from_position():
    """A body shifted as a whole costs only the root term; a bent limb only the root-relative one."""
    ref = _features(1)[0]
    sim = _features(1)[np.array([0, 0])]
    sim.joints = sim.joints.copy()
    sim.joints[0] += [0.1, -0.2, 0.0]  # the whole body moved by sqrt(0.05) m
    _, joints, root = loss_tra(sim, ref)
    np.testing.assert_allclose(joints, [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(root, [0.05, 0.0], atol=1e-12)


def test_rotation_distance_is_geodesic_and_wraps():
    a = np.array([[np.pi - 0.05, 0, 0]])
    b = np.array([[-(np.pi - 0.05), 0, 0]])  # 0.1 rad apart across the wrap
    np.testing.assert_allclose(rotation_distance_sq(a, b), [0.01], rtol=1e-6)


def test_balance_ignores_vertical_and_uses_end_effectors():
    ref = _features(1)[0]
    sim = _features(1)[np.array([0])]
    sim.joints = sim.joints.copy()
    sim.joints[0, list(END_EFFECTORS), 2] += 1.0  # lift all end effectors: planar vectors unchanged
    sim.joints[0, 3] += 5.0  # a non-end-effector joint: ignored
    sim.com_vel = sim.com_vel + np.array([0.0, 2.0, 0.0])
    ee, comv = loss_ban(sim, ref)
    np.testing.assert_allclose(ee, [0.0], atol=1e-12)
    np.testing.assert_allclose(comv, [4.0])
    sim.com = sim.com + np.array([0.1, 0.0, 7.0])  # CoM shifted 0.1 m in x: 5 effectors x 0.01
    ee, _ = loss_ban(sim, ref)
    np.testing.assert_allclose(ee, [0.05])


def test_spin_term_is_the_squared_angular_momentum_difference():
    ref = _features(1)[0]
    sim = _features(2)[np.array([0, 0])]
    sim.com = sim.com.copy()
    sim.com[1] += 1.0  # where the body is does not matter, only its spin
    sim.ang_mom = np.stack([ref.ang_mom, ref.ang_mom + np.array([0.0, 0.3, -0.4])])
    np.testing.assert_allclose(loss_terms(sim, ref)["ban_ang_mom"], [0.0, 0.25])


def test_reprojection_confidence_weighted():
    cam = Camera(K=[[100, 0, 50], [0, 100, 50], [0, 0, 1]], R=np.eye(3), t=[0, 0, 0], width=100, height=100)
    kp3 = np.zeros((1, 17, 3))
    kp3[..., 2] = 2.0  # all on the optical axis at depth 2 -> pixel (50, 50)
    kp2 = np.full((17, 2), 50.0)
    kp2[0] = [53.0, 54.0]  # 5 px off
    kp2[1] = [np.nan, np.nan]  # missing detection
    conf = np.zeros(17)
    conf[0] = 0.5
    conf[1] = 1.0
    np.testing.assert_allclose(loss_reproj(kp3, kp2, conf, cam), [12.5])
    with pytest.raises(MoconError, match="2D keypoints"):
        loss_reproj(kp3, kp2[:15], conf, cam)
    # as a length at the person: 5 px at depth 2 with f = 100 (50 px/m) is 0.1 m
    scale = cam.pixels_per_metre(kp3[0, 0])
    assert scale == pytest.approx(50.0)
    np.testing.assert_allclose(loss_reproj(kp3, kp2, conf, cam, scale), [0.5 * 0.1**2])
    with pytest.raises(MoconError, match="pixels per metre"):
        loss_reproj(kp3, kp2, conf, cam, 0.0)


def test_reprojection_in_metres_does_not_depend_on_the_person_s_size_in_the_image():
    """The same 3D error seen from 2 m and from 20 m: the pixel error is 10x smaller from afar, the
    error at the person's scale the same."""
    cam = Camera(K=[[1000, 0, 500], [0, 1000, 500], [0, 0, 1]], R=np.eye(3), t=[0, 0, 0], width=1000,
                 height=1000)  # fmt: skip
    out = []
    for depth in (2.0, 20.0):
        truth = np.zeros((17, 3))
        truth[:, 0] = np.linspace(-0.3, 0.3, 17)
        truth[:, 2] = depth
        kp2 = cam.project(truth)
        moved = truth + [0.05, 0.0, 0.0]  # 5 cm sideways
        px = loss_reproj(moved[None], kp2, np.ones(17), cam)
        m = loss_reproj(moved[None], kp2, np.ones(17), cam, cam.pixels_per_metre(truth[8]))
        out.append((px[0], m[0]))
    assert out[0][0] == pytest.approx(100.0 * out[1][0], rel=1e-6)  # px^2: 100x less from 10x as far
    assert out[0][1] == pytest.approx(out[1][1], rel=1e-6) == pytest.approx(17 * 0.05**2)


def test_weighted_sum_uses_config_weights():
    w = weights_from(config.load("control")["weights"])
    terms = {t: np.full(2, float(i + 1)) for i, t in enumerate(TERMS)}
    expected = sum(w[t] * (i + 1) for i, t in enumerate(TERMS))
    np.testing.assert_allclose(loss_sam(terms, w), [expected, expected])
    with pytest.raises(MoconError, match=TERMS[-1]):
        weights_from({t: 1.0 for t in TERMS[:-1]})


def test_root_orientation_term():
    f = _features(2)
    sim = f[[0, 0]]
    sim.rot = sim.rot.copy()
    sim.rot[1, 0] = f.rot[0, 0] + np.array([0.0, 0.0, 0.2])  # 0.2 rad more about z (small: ~ additive)
    sim.rot[1, 5] += 1.0  # another joint: not the root's term
    t = loss_terms(sim, f[0:1])
    assert t["root_rot"][0] == pytest.approx(0.0, abs=1e-12)
    assert 0.01 < t["root_rot"][1] < 0.06


def test_slide_counts_only_planted_feet_and_horizontal_motion():
    f = _features(1)
    start = f.joints[0]
    sim = f[[0, 0, 0]]
    sim.joints = np.repeat(start[None], 3, axis=0)
    sim.joints[1, 10, 0] += 0.03  # left toes slid 3 cm
    sim.joints[2, 11, 2] += 0.05  # right toes lifted 5 cm: not a slide
    starts = np.repeat(start[None], 3, axis=0)
    both = loss_slide(sim.joints, starts, np.array([True, True]))
    np.testing.assert_allclose(both, [0.0, 0.03**2, 0.0], atol=1e-12)
    right_only = loss_slide(sim.joints, starts, np.array([False, True]))
    np.testing.assert_allclose(right_only, [0.0, 0.0, 0.0], atol=1e-12)
    t = loss_terms(sim, f[0:1], start=starts, planted=np.array([True, False]))
    np.testing.assert_allclose(t["foot_slide"], [0.0, 0.03**2, 0.0], atol=1e-12)


def test_shape_mismatch_is_a_mocon_error():
    f = _features(2)
    ref = f[0]
    ref.joints = ref.joints[:20]
    with pytest.raises(MoconError, match="joints"):
        loss_terms(f, ref)
