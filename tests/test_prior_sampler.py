"""mocon.prior.sampler: the shipped prior as a tracker sampler, better than an untrained network."""

import numpy as np
import pytest

from mocon.control.samplers import ReferenceFrame, Sampler, correction_bounds
from mocon.control.tracker import lead_targets
from mocon.prior.dataset import add_noise, clip_states, make_dynamics, prior_config, score_corrections
from mocon.prior.networks import Prior
from mocon.prior.sampler import PriorSampler, default_weights


@pytest.fixture(scope="module")
def dyn():
    d = make_dynamics(nthread=1)
    yield d
    d.close()


@pytest.fixture(scope="module")
def heldout(dyn):
    """Pairs from the clips held apart from the default prior's training (kick, jump), with noise."""
    rng = np.random.default_rng(5)
    prev, ref = [], []
    for clip in ("kick", "jump"):
        s = clip_states(dyn, clip, 30.0)
        for t in rng.choice(np.arange(1, len(s)), size=6, replace=False):
            prev.append(s[t - 1])
            ref.append(s[t])
    states = add_noise(np.stack(prev), prior_config()["dataset"]["noise"], rng)
    return states, np.stack(ref)


def test_shipped_weights_are_small_and_load():
    path = default_weights()
    assert path.is_file() and path.stat().st_size < 2 * 1024 * 1024
    assert isinstance(PriorSampler(), Sampler)


def test_proposals_shapes_bounds_redraw(heldout):
    states, ref = heldout
    smp = PriorSampler()
    frame = ReferenceFrame(index=1, pose=ref[0, 6:57], state=ref[0])
    dq = smp.propose(states[:3], frame, 5, np.random.default_rng(0))
    lo, hi = correction_bounds()
    assert dq.shape == (3, 5, 51) and (dq >= lo).all() and (dq <= hi).all()
    fixed = hi == lo
    assert np.all(dq[..., fixed] == 0)
    assert smp.redraw(np.array([2, 0]), np.random.default_rng(1)).shape == (2, 51)


def _mean_loss(dyn, smp, states, ref, n=16, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(len(states)):
        frame = ReferenceFrame(index=1, pose=ref[i, 6:57], state=ref[i])
        dq = smp.propose(states[i : i + 1], frame, n, rng)
        base = lead_targets(ref[i : i + 1], smp.target_lead)  # the tracker's base target
        loss, _ = score_corrections(dyn, states[i : i + 1], ref[i : i + 1], base, dq)
        out.append(np.minimum(loss, 1e3))  # a blown-up rollout counts as a large loss
    return float(np.mean(out))


def test_trained_prior_beats_untrained_on_heldout_pairs(dyn, heldout):
    states, ref = heldout
    trained = PriorSampler()  # as the tracker samples it (prior.yaml sampler.sigma_scale)
    torch_seed = 0
    import torch

    torch.manual_seed(torch_seed)
    fresh = Prior(trained.model.net_cfg, trained.model.encoder.free.numpy())
    # same input normalisation: only the learnt weights differ
    fresh.encoder.norm.load_state_dict(trained.model.encoder.norm.state_dict())
    fresh.extra = dict(trained.model.extra)  # the same base-target convention
    untrained = PriorSampler(fresh)
    l_trained = _mean_loss(dyn, trained, states, ref)
    l_untrained = _mean_loss(dyn, untrained, states, ref)
    assert l_trained < l_untrained, (l_trained, l_untrained)


def test_tracker_runs_with_the_prior(dyn):
    from mocon.control.tracker import Tracker, TrackSettings
    from mocon.formats.deepmimic import load_deepmimic

    motion = load_deepmimic("kick", fps=30, rest=dyn.character.rest_joints).slice(0, 4)
    settings = TrackSettings.from_config(num_samples=8, num_saved=2)
    res = Tracker(dyn, PriorSampler(), settings).track(motion, seed=0)
    assert res.best.frames_done == 4


def test_exploration_share_draws_from_the_uniform_box(heldout):
    """prior.yaml sampler.explore: that share of the draws comes from U(-w, w), the rest from the
    encoder's Gaussian (here nearly a point, so the two are told apart); a share outside [0, 1) is refused."""
    from mocon.control.samplers import sampling_widths
    from mocon.errors import MoconError

    states, ref = heldout
    frame = ReferenceFrame(index=1, pose=ref[0, 6:57], state=ref[0])
    point = PriorSampler(sigma_scale=1e-9, explore=0.0)
    mu = point.propose(states[:2], frame, 1, np.random.default_rng(0))[:, 0]
    mixed = PriorSampler(sigma_scale=1e-9, explore=0.3)
    dq = mixed.propose(states[:2], frame, 400, np.random.default_rng(1))
    lo, hi = correction_bounds()
    at_mu = np.all(np.abs(dq - np.clip(mu[:, None], lo, hi)) < 1e-6, axis=-1)  # (2, 400)
    assert 0.6 < at_mu.mean() < 0.8
    w = sampling_widths()
    box = dq[~at_mu]
    assert (np.abs(box) <= w + 1e-12).all()
    inside = (w > 0) & (w <= np.minimum(-lo, hi))  # boxes the correction bounds do not clip
    assert inside.sum() > 20
    np.testing.assert_allclose(box[:, inside].std(axis=0) / w[inside], 1 / np.sqrt(3), atol=0.08)
    assert mixed.redraw(np.array([1, 0, 1]), np.random.default_rng(2)).shape == (3, 51)
    with pytest.raises(MoconError, match="exploration share"):
        PriorSampler(explore=1.0)
