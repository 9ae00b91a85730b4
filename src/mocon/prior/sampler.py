"""The trained distribution prior as a sampler of the tracker (paper, "Motion capture with neural
motion control"): for each saved start state the encoder regresses ``(mu, sigma)`` of the correction
from (state, reference pose) and ``n`` corrections are drawn from that Gaussian, clipped to the
correction bounds. With an exploration share ``e`` (``prior.yaml`` ``sampler.explore``;
``fitted_explore`` for a reference fitted to keypoints) that share of each start state's draws comes
instead from the uniform sampler's box ``U(-w, w)`` (``w``: :func:`mocon.control.samplers.sampling_widths`):
a mixture ``(1 - e) N(mu, sigma) + e U(-w, w)`` that keeps some proposals away from a mean the prior
got wrong. One round per frame; no adaptation. Implements :class:`mocon.control.samplers.Sampler`; the
caller hands it to the tracker (``control`` never imports ``prior``).
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

import numpy as np
import torch

from mocon import config
from mocon.body.skeleton import NUM_ACTUATED_DOF
from mocon.control.samplers import ReferenceFrame, Sampler, correction_bounds, make_sampler, sampling_widths
from mocon.errors import MoconError
from mocon.prior.features import encoder_input
from mocon.prior.networks import Prior
from mocon.sim.state import Q_DIM


def sampler_named(
    name: str, weights: str | os.PathLike[str] | Prior | None = None, fitted: bool = False
) -> Sampler:
    """The sampler ``name`` ("prior": :class:`PriorSampler` with ``weights``, default the shipped ones;
    else :func:`mocon.control.samplers.make_sampler`); ``fitted``: for a reference fitted to 2D keypoints
    (their settings from the configs' fitted sections)."""
    if name == "prior":
        return PriorSampler(weights, fitted=fitted)
    return make_sampler(name, fitted=fitted)


def default_weights() -> Path:
    """The shipped prior for the default character (FreeBody zero shape), ``mocon/prior/data/prior.pt``."""
    return Path(str(resources.files("mocon.prior").joinpath("data/prior.pt")))


class PriorSampler(Sampler):
    """Draws corrections from the encoder's Gaussian ``N(mu(s, q~), diag(sigma(s, q~)^2))``."""

    name = "prior"
    rounds = 1

    def __init__(
        self,
        weights: str | os.PathLike[str] | Prior | None = None,
        sigma_scale: float | None = None,
        target_lead: float | None = None,
        explore: float | None = None,
        fitted: bool = False,
    ):
        if isinstance(weights, Prior):
            self.model = weights
        else:
            path = default_weights() if weights is None else Path(weights)
            if not path.is_file():
                raise MoconError(f"{path}: no such prior weights file")
            self.model = Prior.load(path)
        self.model.eval()
        cfg = config.load("prior")["sampler"]
        if sigma_scale is None:  # a reference fitted to 2D keypoints is tracked at its own scale
            sigma_scale = cfg["fitted_sigma_scale" if fitted else "sigma_scale"]
        if not (np.isfinite(sigma_scale) and sigma_scale > 0):
            raise MoconError(f"prior sampler: sigma scale must be positive, got {sigma_scale}")
        self.sigma_scale = float(sigma_scale)
        share = cfg["fitted_explore" if fitted else "explore"] if explore is None else explore
        if not (np.isfinite(share) and 0.0 <= share < 1.0):
            raise MoconError(f"prior sampler: exploration share must be in [0, 1), got {share}")
        self.explore = float(share)
        self.widths = sampling_widths()
        lead = config.load("control").get("target_lead", 0.0) if target_lead is None else target_lead
        self.target_lead = float(lead)
        self.lower, self.upper = correction_bounds()
        self._mu = np.zeros((0, NUM_ACTUATED_DOF))
        self._sigma = np.zeros((0, NUM_ACTUATED_DOF))

    def distribution(self, states: np.ndarray, ref_q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(mu, sigma), each (K, 51), for start states (K, 114) and reference poses (K or 1, 57)."""
        states = np.atleast_2d(np.asarray(states, dtype=np.float64))
        ref_q = np.broadcast_to(np.atleast_2d(ref_q)[:, :Q_DIM], (states.shape[0], Q_DIM))
        x = torch.as_tensor(encoder_input(states, ref_q), dtype=torch.float32)
        with torch.no_grad():
            mu, log_s = self.model.encoder(x)
        return mu.double().numpy(), np.exp(log_s.double().numpy()) * self.sigma_scale

    def _draw(self, mu: np.ndarray, sigma: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
        eps = rng.normal(size=(mu.shape[0], n, NUM_ACTUATED_DOF))
        dq = mu[:, None] + sigma[:, None] * eps
        if self.explore > 0:  # the mixture's uniform share (module text), chosen per draw
            wide = rng.random((mu.shape[0], n, 1)) < self.explore
            box = self.widths * rng.uniform(-1.0, 1.0, dq.shape)
            dq = np.where(wide, box, dq)
        return np.clip(dq, self.lower, self.upper)

    def propose(
        self, states: np.ndarray, reference: ReferenceFrame, n: int, rng: np.random.Generator
    ) -> np.ndarray:
        self._last_reference = reference
        mu, self._sigma = self.distribution(states, np.asarray(reference.state)[:Q_DIM])
        self._mu = mu + self._base_offset(reference)
        return self._draw(self._mu, self._sigma, n, rng)

    def _base_offset(self, reference: ReferenceFrame) -> np.ndarray:
        """The prior's corrections are relative to the base target of its training data,
        ``R(q~) exp(lead_data w~)`` (``target_lead`` recorded in the weights; 0, i.e. the paper's
        ``q~ + dq``, for weights that record none); the tracker adds them to its own base
        ``R(q~) exp(target_lead w~)``: shift by the difference so the absolute targets agree."""
        data_lead = float(self.model.extra.get("target_lead", 0.0))
        if self.target_lead == data_lead:
            return np.zeros(NUM_ACTUATED_DOF)
        from mocon.control.tracker import lead_targets

        ref = np.asarray(reference.state, dtype=np.float64)[None]
        return lead_targets(ref, data_lead)[0] - lead_targets(ref, self.target_lead)[0]

    def redraw(self, state_index: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        idx = np.asarray(state_index, dtype=int)
        return self._draw(self._mu[idx], self._sigma[idx], 1, rng)[:, 0]
