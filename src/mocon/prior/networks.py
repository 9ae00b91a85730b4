"""The distribution encoder and the pose decoder (paper, "Distribution prior training"; supplement:
"six and four fully-connected layers, with batch normalization and LeakyReLU").

* :class:`DistributionEncoder` ``Q(dq | s_{t-1}, q~_t)``: the normalised heading-frame state (114) and
  reference pose (57) (:mod:`mocon.prior.features`) -> ``(mu, log sigma)`` of a diagonal Gaussian over
  the 51-D correction. Coordinates whose correction bound has zero width (knee z, neck y/z) are pinned
  to ``mu = 0``, ``sigma = exp(log_sigma_min)``.
* :class:`PoseDecoder`: a target pose ``q_bar = q~_t + dq`` (51) and the normalised state -> the
  simulated joint pose (51, as a residual on the target) and the 24 joint positions (72, heading frame
  of ``s_{t-1}``): the differentiable stand-in of the physical branch.

Hidden layers are ``Linear -> BatchNorm1d -> LeakyReLU``; the last layer is linear. The input
normalisation (mean, std per input) is a pair of buffers, so it is saved with the weights.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import nn

from mocon.body.skeleton import NUM_ACTUATED_DOF, NUM_JOINTS
from mocon.prior.features import INPUT_DIM

STATE_DIM = 114


def mlp(n_in: int, hidden: int, n_out: int, layers: int, slope: float) -> nn.Sequential:
    """``layers`` fully connected layers: (layers - 1) x [Linear, BatchNorm1d, LeakyReLU], Linear."""
    mods: list[nn.Module] = []
    d = n_in
    for _ in range(layers - 1):
        mods += [nn.Linear(d, hidden), nn.BatchNorm1d(hidden), nn.LeakyReLU(slope)]
        d = hidden
    mods.append(nn.Linear(d, n_out))
    return nn.Sequential(*mods)


class Normalizer(nn.Module):
    def __init__(self, dim: int) -> None:
        super().__init__()
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("std", torch.ones(dim))

    def fit(self, x: np.ndarray) -> None:
        x = np.asarray(x, dtype=np.float64)
        self.mean.copy_(torch.as_tensor(x.mean(axis=0), dtype=torch.float32))
        self.std.copy_(torch.as_tensor(np.maximum(x.std(axis=0), 1e-3), dtype=torch.float32))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) / self.std


class DistributionEncoder(nn.Module):
    def __init__(
        self,
        hidden: int = 192,
        layers: int = 6,
        slope: float = 0.2,
        log_sigma_min: float = -6.0,
        log_sigma_max: float = 0.0,
        free: np.ndarray | None = None,
    ) -> None:
        super().__init__()
        self.norm = Normalizer(INPUT_DIM)
        self.net = mlp(INPUT_DIM, hidden, 2 * NUM_ACTUATED_DOF, layers, slope)
        free_t = torch.ones(NUM_ACTUATED_DOF, dtype=torch.bool) if free is None else torch.as_tensor(free)
        self.register_buffer("free", free_t.to(torch.bool))
        self.log_sigma_min, self.log_sigma_max = float(log_sigma_min), float(log_sigma_max)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Raw inputs (B, 171) -> mu (B, 51), log sigma (B, 51)."""
        out = self.net(self.norm(x))
        mu, log_sigma = out[:, :NUM_ACTUATED_DOF], out[:, NUM_ACTUATED_DOF:]
        # log sigma starts near log(0.05 rad) for a zero output, and stays within the clamp
        log_sigma = torch.clamp(log_sigma - 3.0, self.log_sigma_min, self.log_sigma_max)
        mu = torch.where(self.free, mu * 0.1, torch.zeros_like(mu))
        log_sigma = torch.where(self.free, log_sigma, torch.full_like(log_sigma, self.log_sigma_min))
        return mu, log_sigma


class PoseDecoder(nn.Module):
    def __init__(self, hidden: int = 192, layers: int = 4, slope: float = 0.2) -> None:
        super().__init__()
        self.norm = Normalizer(STATE_DIM)
        self.net = mlp(NUM_ACTUATED_DOF + STATE_DIM, hidden, NUM_ACTUATED_DOF + 3 * NUM_JOINTS, layers, slope)

    def forward(self, target: torch.Tensor, state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Target poses (B, 51), raw heading-frame states (B, 114) -> pose (B, 51), joints (B, 24, 3)."""
        out = self.net(torch.cat([target, self.norm(state)], dim=1))
        pose = target + out[:, :NUM_ACTUATED_DOF]
        joints = out[:, NUM_ACTUATED_DOF:].reshape(-1, NUM_JOINTS, 3)
        return pose, joints


class Prior(nn.Module):
    """Encoder and decoder together, with the settings that built them (saved in the weights file)."""

    def __init__(self, net_cfg: dict[str, Any], free: np.ndarray | None = None) -> None:
        super().__init__()
        self.net_cfg = dict(net_cfg)
        self.extra: dict[str, Any] = {}  # what training recorded (stage, epoch, data, target_lead)
        c = self.net_cfg
        self.encoder = DistributionEncoder(
            int(c["encoder_hidden"]), int(c["encoder_layers"]), float(c["leaky_slope"]),
            float(c["log_sigma_min"]), float(c["log_sigma_max"]), free,
        )  # fmt: skip
        self.decoder = PoseDecoder(
            int(c["decoder_hidden"]), int(c["decoder_layers"]), float(c["leaky_slope"])
        )

    def save(self, path: Any, extra: dict[str, Any] | None = None) -> None:
        from mocon.fileio import atomic_path

        blob = {"net_cfg": self.net_cfg, "state_dict": self.state_dict(), "extra": extra or {}}
        with atomic_path(path) as tmp:
            torch.save(blob, tmp)

    @classmethod
    def load(cls, path: Any) -> Prior:
        from mocon.errors import MoconError

        try:
            blob = torch.load(path, map_location="cpu", weights_only=False)
            model = cls(blob["net_cfg"])
            model.load_state_dict(blob["state_dict"])
            model.extra = dict(blob.get("extra", {}))
        except (OSError, KeyError, RuntimeError, EOFError) as exc:
            raise MoconError(f"{path}: not a prior weights file ({exc})") from None
        model.eval()
        return model


def kl_diag(mu_q: torch.Tensor, log_sq: torch.Tensor, mu_d: torch.Tensor, sd: torch.Tensor,
            mask: torch.Tensor) -> torch.Tensor:  # fmt: skip
    """Eq. 5, KL(Q || D) of diagonal Gaussians, averaged over the free coordinates -> (B,).

    ``KL = log(s_d / s_q) + (s_q^2 + (mu_q - mu_d)^2) / (2 s_d^2) - 1/2`` per coordinate.
    """
    sq2 = torch.exp(2 * log_sq)
    kl = torch.log(sd) - log_sq + (sq2 + (mu_q - mu_d) ** 2) / (2 * sd**2) - 0.5
    m = mask.to(kl.dtype)
    return (kl * m).sum(dim=1) / m.sum().clamp(min=1)
