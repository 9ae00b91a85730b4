import numpy as np
import pytest

from mocon.control.samplers import (
    CentredSampler,
    CMAESSampler,
    GaussianSampler,
    ReferenceFrame,
    UniformSampler,
    correction_bounds,
    make_sampler,
    sampling_widths,
)
from mocon.errors import MoconError


def _ref(index: int = 0) -> ReferenceFrame:
    return ReferenceFrame(index=index, pose=np.zeros(51), state=np.zeros(114))


def test_bounds_follow_the_supplement_table():
    lo, hi = correction_bounds()
    assert lo.shape == hi.shape == (51,)
    assert (lo <= 0).all() and (hi >= 0).all()
    # left hip is the first movable joint: [-2, 2, -0.57, 0.57, -0.27, 0.27]
    np.testing.assert_allclose(lo[:3], [-2.0, -0.57, -0.27])
    np.testing.assert_allclose(hi[:3], [2.0, 0.57, 0.27])
    with pytest.raises(MoconError, match="left_hip"):
        correction_bounds({})


def test_widths_are_the_public_samcon_legs_and_upper_back():
    w = sampling_widths()
    assert w.shape == (51,) and (w >= 0).all()
    np.testing.assert_allclose(w[:9], [0.8, 0.2, 0.6, 0.2, 0.0, 0.0, 0.6, 0.4, 0.2])  # left hip, knee, ankle
    with pytest.raises(MoconError, match="left_hip"):
        sampling_widths({})
    with pytest.raises(MoconError, match=">= 0"):
        sampling_widths({"left_hip": [-0.1, 0, 0]})


@pytest.mark.parametrize("cls", [UniformSampler, GaussianSampler])
def test_width_samplers_are_symmetric_and_stay_within_bounds(cls):
    lo, hi = correction_bounds()
    w = sampling_widths()
    s = cls(scale=1.0 if cls is UniformSampler else 2.0)
    x = s.propose(np.zeros((3, 2000)), _ref(), 2000, np.random.default_rng(0))
    assert x.shape == (3, 2000, 51)
    assert (x >= lo - 1e-12).all() and (x <= hi + 1e-12).all()
    assert (x[..., w == 0] == 0).all()  # joints without a width are not sampled
    # zero mean where the bounds do not clip: no systematic bend (the old bound-scaled box bent the
    # knees by +0.32 rad on average)
    inside = (lo <= -3 * s.spread) & (hi >= 3 * s.spread)
    assert inside.sum() > 5 and np.abs(x.mean(axis=(0, 1))[inside]).max() < 0.03
    if cls is UniformSampler:  # fills [-w, w] where the bounds allow it
        free = (w > 0) & (lo <= -w) & (hi >= w)
        np.testing.assert_allclose(x.min(axis=(0, 1))[free], -w[free], rtol=0.02)
        np.testing.assert_allclose(x.max(axis=(0, 1))[free], w[free], rtol=0.02)
    r = s.redraw(np.array([0, 2]), np.random.default_rng(1))
    assert r.shape == (2, 51) and (r >= lo - 1e-12).all() and (r <= hi + 1e-12).all()


def test_correlated_corrections_move_less_per_frame_with_the_same_spread():
    """AR(1): draws centre on rho x the parent's correction with sqrt(1 - rho^2) of the spread, so a path
    keeps the box's stationary spread while its frame-to-frame change shrinks."""
    w = sampling_widths()
    free = w > 0
    rho = 0.9
    s = UniformSampler(scale=0.5, correlation=rho)
    prev = np.where(free, 0.3 * s.spread, 0.0)[None]  # one start state, inside the box
    ref = ReferenceFrame(index=1, pose=np.zeros(51), state=np.zeros(114), previous=prev)
    x = s.propose(np.zeros((1, 114)), ref, 4000, np.random.default_rng(0))[0]
    np.testing.assert_allclose(x.mean(axis=0)[free], rho * prev[0, free], atol=0.01)
    # uniform innovation on +-sqrt(1 - rho^2) * spread: std = that / sqrt(3)
    inner = free & (np.abs(prev[0]) + s.spread <= np.minimum(-s.lower, s.upper))
    expected = np.sqrt(1 - rho**2) * s.spread[inner] / np.sqrt(3)
    np.testing.assert_allclose(x.std(axis=0)[inner], expected, rtol=0.05)
    # the first frame (no parent) draws around zero; a long path keeps the independent box's spread
    first = s.propose(np.zeros((1, 114)), _ref(), 10, np.random.default_rng(1))[0]
    assert np.abs(first.mean(axis=0)[free]).max() < 0.6 * s.spread.max()
    rng, path = np.random.default_rng(2), [np.zeros((64, 51))]
    for t in range(200):
        r = ReferenceFrame(index=t, pose=np.zeros(51), state=np.zeros(114), previous=path[-1])
        path.append(s.propose(np.zeros((64, 114)), r, 1, rng)[:, 0])
    p = np.array(path[50:])  # (T, 64, 51) after the start-up
    iid = UniformSampler(scale=0.5).propose(np.zeros((1, 114)), _ref(), 20000, np.random.default_rng(3))[0]
    np.testing.assert_allclose(p.std(axis=(0, 1))[inner], iid.std(axis=0)[inner], rtol=0.1)
    step = np.abs(np.diff(p, axis=0)).mean(axis=(0, 1))[inner]
    iid_step = np.abs(np.diff(iid, axis=0)).mean(axis=0)[inner]
    assert (step < 0.6 * iid_step).all()  # sqrt(2 (1 - rho)) = 0.45 of the independent change
    with pytest.raises(MoconError, match="correlation"):
        UniformSampler(scale=1.0, correlation=1.0)
    with pytest.raises(MoconError, match="follow"):
        GaussianSampler(scale=1.0, follow=True, correlation=0.5)
    assert make_sampler("uniform", {"correlation": 0.7})._carry == 0.7


def test_centred_sampler_draws_the_narrow_box_about_each_frames_centre():
    """Refinement draws lie in c_t +- scale w (clipped to the bounds), centred on c_t of the frame asked
    for (the last row past the end), also when redrawn; a centre of the wrong shape is refused."""
    rng = np.random.default_rng(0)
    w, (lo, hi) = sampling_widths(), correction_bounds()
    centres = rng.uniform(-0.1, 0.1, (5, 51)) * (w > 0)
    s = CentredSampler(centres, 0.3)
    for index, row in ((2, 2), (9, 4)):
        x = s.propose(np.zeros((3, 114)), _ref(index), 4000, rng)
        c = np.clip(centres[row], lo, hi)
        assert x.shape == (3, 4000, 51)
        assert (np.abs(x - centres[row]) <= 0.3 * w + 1e-12).all() and (x >= lo).all() and (x <= hi).all()
        np.testing.assert_allclose(x.reshape(-1, 51).mean(0), c, atol=0.01)
        r = s.redraw(np.array([0, 2]), rng)
        assert r.shape == (2, 51) and (np.abs(r - centres[row]) <= 0.3 * w + 1e-12).all()
    with pytest.raises(MoconError, match="centres"):
        CentredSampler(np.zeros((5, 50)), 0.3)


def test_uniform_scale_shrinks_the_box():
    w = sampling_widths()
    x = UniformSampler(scale=0.1).propose(np.zeros((1, 114)), _ref(), 200, np.random.default_rng(0))
    assert (np.abs(x) <= 0.1 * w + 1e-12).all()


def _run_cmaes(s, target, k, rng, invalid=True):
    lo, hi = s.lower, s.upper
    means = []
    for _ in range(s.rounds):
        x = s.propose(np.zeros((k, 114)), _ref(0), 0, rng)
        assert x.shape == (k, s.popsize, 51)
        assert (x >= lo - 1e-9).all() and (x <= hi + 1e-9).all()
        assert (x[..., hi == lo] == 0).all()  # zero-width coordinates are not searched
        f = np.sum((x - target) ** 2, axis=-1)
        if invalid and len(means) == 3:
            f[0, 0] = np.inf  # an invalid rollout is tolerated
        s.observe(x, f)
        means.append(np.nanmean(np.where(np.isfinite(f), f, np.nan)))
    return np.asarray(means)


def test_cmaes_converges_on_a_low_dimensional_objective():
    lo, hi = np.zeros(51), np.zeros(51)
    lo[:6], hi[:6] = -1.0, 1.0  # 6 free coordinates
    target = np.zeros(51)
    target[:6] = [0.5, -0.3, 0.2, 0.7, -0.6, 0.1]
    s = CMAESSampler(popsize=6, generations=30, sigma0=0.2, bounds=(lo, hi))
    means = _run_cmaes(s, target, 2, np.random.default_rng(0))
    assert means[-3:].mean() < 0.1 * means[0]
    np.testing.assert_allclose(s.best()[:, :6], np.tile(target[:6], (2, 1)), atol=0.25)


def test_cmaes_improves_the_paper_objective_dimension():
    lo, hi = correction_bounds()
    rng = np.random.default_rng(0)
    target = np.where(hi > lo, 0.05 * (hi - lo) * rng.uniform(-1, 1, 51), 0.0)
    s = CMAESSampler(popsize=6, generations=30, sigma0=0.05)
    means = _run_cmaes(s, target, 2, rng)
    # 180 evaluations in 47-D: CMA-ES mostly narrows the distribution around good samples
    assert means[-5:].mean() < means[:5].mean()
    assert all(es.sigma < 0.05 for es in s._es)
    assert s.best().shape == (2, 51)
    # a new frame starts fresh instances, warm-started at the previous corrections
    prev = s.best()
    ref = ReferenceFrame(index=1, pose=np.zeros(51), state=np.zeros(114), previous=prev)
    s.propose(np.zeros((2, 114)), ref, 0, rng)
    for i, es in enumerate(s._es):
        np.testing.assert_allclose(s._embed(np.asarray(es.x0)), prev[i], atol=0.01)


def test_cmaes_spread_from_the_widths_searches_only_sampled_joints():
    s = CMAESSampler(popsize=6, generations=2, sigma0=0.5, stds=sampling_widths())
    x = s.propose(np.zeros((2, 114)), _ref(0), 0, np.random.default_rng(0))
    assert (x[..., sampling_widths() == 0] == 0).all() and np.abs(x).max() > 0.05


def test_make_sampler_reads_config_and_rejects_unknown():
    assert make_sampler("cmaes").rounds == 30
    assert make_sampler("cmaes").popsize == 6
    assert make_sampler("uniform").rounds == 1
    with pytest.raises(MoconError, match="unknown sampler"):
        make_sampler("bogus")
    with pytest.raises(MoconError, match="scale"):
        UniformSampler(scale=-1.0)
