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


def _fresh_like(trained: PriorSampler) -> PriorSampler:
    """An untrained network with the trained one's input normalisation and conventions."""
    import torch

    torch.manual_seed(0)
    fresh = Prior(trained.model.net_cfg, trained.model.encoder.free.numpy())
    fresh.encoder.norm.load_state_dict(trained.model.encoder.norm.state_dict())
    fresh.extra = dict(trained.model.extra)  # the same base-target convention
    return PriorSampler(fresh, sigma_scale=1.0)


def test_trained_prior_beats_untrained_on_heldout_pairs(dyn):
    """The shipped prior predicts the beam pseudo ground truth (prior.yaml dataset.pseudo_gt: beam) of
    a clip held apart from its training (kick) far better than an untrained network: mean KL(Q || D)
    over the pairs of a short track (its own targets are noisy at this N and K; the shipped weights
    came from N=1000, K=20)."""
    import torch

    from mocon.control.samplers import make_sampler
    from mocon.control.tracker import Tracker, TrackSettings
    from mocon.formats.deepmimic import load_deepmimic
    from mocon.prior.dataset import beam_pairs
    from mocon.prior.networks import kl_diag

    settings = TrackSettings.from_config(num_samples=96, num_saved=8)
    tracker = Tracker(dyn, make_sampler("uniform"), settings)
    tracker.setup(load_deepmimic("kick", fps=30, body=dyn.body).slice(0, 8), None)
    pairs, _, _ = beam_pairs(tracker, 0, float(prior_config()["dataset"]["min_std"]))
    assert len(pairs["frame"]) >= 8 * 4

    def kl(smp: PriorSampler) -> float:
        mu, sigma = smp.distribution(pairs["state"], pairs["ref_state"][:, :57])
        free = torch.as_tensor(smp.model.encoder.free.numpy())
        q_mu, q_s, d_mu, d_s = (torch.as_tensor(v) for v in (mu, sigma, pairs["mu"], pairs["std"]))
        return float(kl_diag(q_mu, torch.log(q_s), d_mu, d_s, free).mean())

    trained = PriorSampler(sigma_scale=1.0)
    l_trained, l_untrained = kl(trained), kl(_fresh_like(trained))
    assert l_trained < 0.5 * l_untrained, (l_trained, l_untrained)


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
