import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mocon.body.skeleton import FEET
from mocon.eval import metrics


def _walk(t: int = 20, j: int = 24, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.normal(scale=0.01, size=(t, j, 3)), axis=0) + rng.normal(size=(1, j, 3))


def test_mpjpe_zero_on_identical_and_hand_computed():
    x = _walk()
    assert metrics.mpjpe(x, x) == 0.0
    y = x.copy()
    y[:, 5] += [0.03, 0.04, 0.0]  # one joint of 24 off by 5 cm
    assert metrics.mpjpe(y, x) == pytest.approx(50.0 / 24)
    # root-relative: a global shift changes nothing, unless asked for absolute positions
    assert metrics.mpjpe(x + [1.0, 2.0, 3.0], x) == pytest.approx(0.0, abs=1e-9)
    assert metrics.mpjpe(x + [0.0, 0.0, 0.1], x, root=None) == pytest.approx(100.0)


def test_pa_mpjpe_invariant_to_similarity_transform():
    x = _walk()
    rot = Rotation.from_euler("xyz", [0.3, -1.2, 2.0]).as_matrix()
    y = 1.7 * x @ rot.T + np.array([0.5, -3.0, 2.0])
    assert metrics.mpjpe(y, x) > 100
    assert metrics.pa_mpjpe(y, x) == pytest.approx(0.0, abs=1e-6)


def test_pa_mpjpe_does_not_use_reflections():
    x = _walk()
    mirrored = x * np.array([-1.0, 1.0, 1.0])
    assert metrics.pa_mpjpe(mirrored, x) > 1.0


def test_smoothness_zero_for_same_speed_and_hand_computed():
    x = _walk()
    rot = Rotation.from_euler("z", 0.7).as_matrix()
    e_s, sigma_s = metrics.smoothness_error(x @ rot.T + 1.0, x)  # same speeds, other place
    assert e_s == pytest.approx(0.0, abs=1e-9) and sigma_s == pytest.approx(0.0, abs=1e-9)
    still = np.zeros((3, 1, 3))
    moving = np.array([[[0, 0, 0]], [[0.01, 0, 0]], [[0.01, 0, 0]]], dtype=float)  # 10 mm, then 0 mm
    e_s, sigma_s = metrics.smoothness_error(moving, still)
    assert e_s == pytest.approx(5.0) and sigma_s == pytest.approx(5.0)


def test_foot_height_error_only_sees_feet_height():
    x = _walk()
    y = x.copy()
    y[:, 10, 2] += 0.02
    y[:, 11, 2] -= 0.04
    y[:, 3] += 1.0  # not a foot
    y[:, 10, :2] += 0.5  # horizontal: not counted
    assert metrics.foot_height_error(y, x) == pytest.approx(30.0)


def test_acceleration_error_zero_for_constant_velocity_offset():
    x = _walk()
    drift = np.arange(x.shape[0])[:, None, None] * np.array([0.01, 0.0, 0.0])
    assert metrics.acceleration_error(x + drift, x) == pytest.approx(0.0, abs=1e-9)
    bump = x.copy()
    bump[5, 0] += [0.0, 0.0, 0.01]  # a 10 mm spike on one of 24 joints
    # second differences at t=4,5,6 change by 10, -20, 10 mm for that joint
    expected = (10 + 20 + 10) / ((x.shape[0] - 2) * 24)
    assert metrics.acceleration_error(bump, x) == pytest.approx(expected)


def test_foot_skating_counts_sliding_contact_frames():
    t, fps = 11, 30.0
    joints = np.zeros((t, 24, 3))
    joints[:, :, 2] = 1.0
    joints[:, 10, 2] = 0.0  # left foot planted...
    joints[:, 11, 2] = 0.5  # right foot in the air, never in contact
    joints[6:, 10, 0] = np.arange(5) * 0.02  # ...then slides 2 cm per frame (0.6 m/s) from frame 6
    # 10 contact pairs; pairs (6,7) .. (9,10) slide: 4 of 10
    assert metrics.foot_skating(joints, fps) == pytest.approx(0.4)
    joints[:, 10, 2] = 0.5
    assert metrics.foot_skating(joints, fps) == 0.0


def test_foot_contacts_measure_from_the_standing_height():
    joints = np.zeros((4, 24, 3))
    joints[:, list(FEET), 2] = [[0.05, 0.2], [0.06, 0.1], [0.2, 0.065], [0.3, 0.05]]
    # each foot's lowest height (5 cm: the joint above the sole) is its standing height
    np.testing.assert_array_equal(metrics.foot_contacts(joints), [[1, 0], [1, 0], [0, 1], [0, 1]])
    np.testing.assert_allclose(metrics.foot_heights(joints), joints[:, list(FEET), 2])
    # a known sole offset instead of the lowest height; a raised ground lowers every height
    np.testing.assert_array_equal(metrics.foot_contacts(joints, sole_offset=0.0), np.zeros((4, 2)))
    raised = metrics.foot_contacts(joints, ground=lambda x, y: np.full_like(x, 0.03), sole_offset=0.02)
    np.testing.assert_array_equal(raised, [[1, 0], [1, 0], [0, 1], [0, 1]])
    # a foot below the ground counts from the ground, not from its deepest point
    joints[0, FEET[0], 2] = -0.05
    assert metrics.foot_contacts(joints)[:, 0].tolist() == [True, False, False, False]


def test_ground_penetration_mean_of_lowest_point_and_terrain():
    pts = np.zeros((4, 2, 3))
    pts[:, 0, 2] = [0.1, -0.01, -0.03, 0.0]
    pts[:, 1, 2] = 1.0
    assert metrics.ground_penetration(pts) == pytest.approx((10 + 30) / 4)

    def step(x, y):
        return np.where(x > 0.5, 0.2, 0.0)

    pts[:, 0, 0] = 1.0  # on the step: all points are 0.2 m lower relative to it
    assert metrics.ground_penetration(pts, ground=step) == pytest.approx((100 + 210 + 230 + 200) / 4)


def test_success_rate_and_shape_errors():
    assert metrics.success_rate([True, False, True, True]) == 0.75
    with pytest.raises(ValueError):
        metrics.success_rate([])
    with pytest.raises(ValueError, match=r"\(T, J, 3\)"):
        metrics.mpjpe(np.zeros((2, 3, 3)), np.zeros((2, 4, 3)))


def test_skating_on_stairs_is_judged_against_the_treads():
    """A foot sliding on a stair tread is a foot on the ground sliding: against the flat floor z = 0 it
    would never count as down (the embedded eval's stairs case had skating 0.00 in every row)."""
    from mocon.eval.metrics import foot_skating
    from mocon.sim.terrain import Stairs, ground_height

    stairs = Stairs()
    ground = ground_height(stairs)
    x = np.array([-1.0, 0.5 + 0.15, 0.5 + 0.45, 0.5 + 0.75])  # the floor, steps 0, 1, 2
    np.testing.assert_allclose(ground(x, np.zeros(4)), [0.0, *(stairs.step_top(i) for i in range(3))])
    t = 10
    joints = np.zeros((t, 24, 3))
    joints[:, :, 2] = 1.0  # the body up in the air
    for f in FEET:  # both feet 3 cm above step 2's tread, sliding 0.3 m/s across the stairs
        joints[:, f] = np.stack([np.full(t, 0.5 + 0.75), 0.01 * np.arange(t), np.full(t, 0.48)], axis=1)
    assert foot_skating(joints, 30.0, ground=ground) == 1.0
    assert foot_skating(joints, 30.0) == 0.0
