"""Samplers of target-pose corrections: the one interface the tracker draws candidates through.

A correction ``dq`` (51-D: axis-angle offsets of the 17 movable joints, ``skeleton.MOVABLE_SMPL`` order)
is added to the reference joint pose, ``q_bar_t = q~_t + dq_t`` (paper, "Sampling-based motion control"),
and the sum is the PD target simulated for one sampling frame.

Per frame the tracker runs ``sampler.rounds`` rounds; in each it calls

    dq = sampler.propose(states, reference, n, rng)     # (K, m, 51) for the K saved start states
    ... simulate, score with L_sam ...
    sampler.observe(dq, losses)                         # (K, m) losses, inf where the rollout blew up

and candidates whose rollout is invalid are redrawn (``sampler.redraw``) at most ``max_resampling``
times per round. Every candidate of every round competes for the K saved states of the next frame.

* :class:`UniformSampler` (Liu et al. 2010): one round, ``n`` uniform draws per start state in the
  supplement's bounds (Table "bounds", ``config/character.yaml``) scaled by ``scale``.
* :class:`GaussianSampler`: one round, a fixed zero-mean Gaussian, per-coordinate sigma proportional to
  the bound width, clipped to the bounds.
* :class:`CMAESSampler` (Liu et al. 2015; the paper's pseudo ground truth, supplement "CMA-ES"):
  one ``(mu_w, lambda)``-CMA-ES (pycma) per start state, adapted within the frame: ``generations``
  rounds of ``popsize`` candidates per start state, all K instances simulated in one batch per round
  (so a frame costs ``K * popsize * generations`` rollouts, 3600 with the paper's K=20, 6, 30; ``n`` is
  ignored). Coordinates with a zero-width bound (knee z, neck y/z) are not searched. Invalid rollouts are
  redrawn from the current distribution (pycma's rejection sampling) at most ``max_resampling`` times
  and otherwise told a penalty above the worst valid loss. With ``warm_start`` the next frame's mean
  starts at the correction that produced the start state.
* :class:`ZeroSampler`: no correction (pure PD to the reference), the baseline.
* The neural distribution prior (``mocon.prior``) implements the same interface and is handed in.
"""

from __future__ import annotations

import warnings
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from mocon import config
from mocon.body.skeleton import MOVABLE_JOINTS, NUM_ACTUATED_DOF
from mocon.errors import MoconError


@dataclass
class ReferenceFrame:
    """What a sampler may look at for the frame being tracked.

    index: frame index in the 30 Hz reference. pose: (51,) reference joint pose (axis-angle, movable
    joints). state: (114,) reference character state at this frame. previous: (K, 51) or None, the
    corrections that produced the K start states (None on the first frame or after a restart).
    """

    index: int
    pose: np.ndarray
    state: np.ndarray
    previous: np.ndarray | None = None


def correction_bounds(table: dict[str, Any] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(lower (51,), upper (51,)) correction bounds in MOVABLE_JOINTS order from ``character.yaml``.

    Each joint's row is ``[-x, +x, -y, +y, -z, +z]`` (radians, supplement Table "bounds").
    """
    table = config.load("character")["bounds"] if table is None else table
    lo, hi = np.zeros(NUM_ACTUATED_DOF), np.zeros(NUM_ACTUATED_DOF)
    for i, joint in enumerate(MOVABLE_JOINTS):
        if joint.name not in table:
            raise MoconError(f"character config: 'bounds' is missing joint '{joint.name}'")
        row = np.asarray(table[joint.name], dtype=np.float64)
        if row.shape != (6,) or not np.isfinite(row).all() or (row[0::2] > row[1::2]).any():
            raise MoconError(
                f"character config: bounds of '{joint.name}' must be 6 numbers lo<=hi, got {row}"
            )
        lo[3 * i : 3 * i + 3], hi[3 * i : 3 * i + 3] = row[0::2], row[1::2]
    return lo, hi


def sampling_widths(table: dict[str, Any] | None = None) -> np.ndarray:
    """(51,) per-coordinate half widths ``w`` (rad) of the sampling distributions, MOVABLE_JOINTS order,
    from ``control.yaml`` (``samplers.widths``: per joint ``[x, y, z]``, symmetric about zero; 0 = the
    coordinate is not sampled)."""
    table = config.load("control")["samplers"]["widths"] if table is None else table
    w = np.zeros(NUM_ACTUATED_DOF)
    for i, joint in enumerate(MOVABLE_JOINTS):
        if joint.name not in table:
            raise MoconError(f"control config: 'samplers.widths' is missing joint '{joint.name}'")
        row = np.asarray(table[joint.name], dtype=np.float64)
        if row.shape != (3,) or not np.isfinite(row).all() or (row < 0).any():
            raise MoconError(
                f"control config: samplers.widths of '{joint.name}' must be 3 numbers >= 0, got {row}"
            )
        w[3 * i : 3 * i + 3] = row
    return w


class Sampler(ABC):
    """Proposes corrections for K start states; adaptive samplers also learn from the losses."""

    name: str = "sampler"
    rounds: int = 1  # propose/observe rounds per frame
    refinable: bool = True  # its trials may be searched again about their corrections (Tracker._refined)

    @abstractmethod
    def propose(
        self, states: np.ndarray, reference: ReferenceFrame, n: int, rng: np.random.Generator
    ) -> np.ndarray:
        """Corrections (K, m, 51) for the start states ``states`` (K, 114); ``n`` is the per-state count."""

    def observe(self, corrections: np.ndarray, losses: np.ndarray) -> None:  # noqa: B027
        """Losses (K, m) of the last proposal (inf: invalid rollout). Non-adaptive samplers ignore it."""

    def redraw(self, state_index: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Fresh corrections (len(state_index), 51) from the current distribution of those start states."""
        fresh = self.propose(np.zeros((len(state_index), 114)), self._last_reference, 1, rng)
        return fresh.reshape(len(state_index), NUM_ACTUATED_DOF)

    def reset(self) -> None:  # noqa: B027
        """Forget any adaptation (start of a trial or a restart)."""

    _last_reference: ReferenceFrame


class _WidthSampler(Sampler):
    """A fixed distribution of per-coordinate spread ``scale * w`` (``w``: :func:`sampling_widths`),
    clipped to the correction bounds, centred on ``mu``: zero, or with ``follow`` the correction that
    produced the start state (a random walk of the corrections along the beam: an offset the PD target
    needs over many frames, e.g. against the body's weight in a crouch, can build up beyond ``w``).

    With ``correlation`` rho in (0, 1) the corrections along a path are a first-order autoregression,

        dq_t = rho dq_{t-1} + sqrt(1 - rho^2) eps_t,    eps_t of spread ``scale * w``,

    whose stationary spread is that of the independent draws (rho = 0), but each frame's PD target moves
    by only ``sqrt(2 (1 - rho))`` of it on average: a stance leg is not kicked to a new random target
    30 times a second."""

    def __init__(
        self,
        scale: float,
        widths: np.ndarray | None = None,
        bounds: tuple[np.ndarray, np.ndarray] | None = None,
        follow: bool = False,
        correlation: float = 0.0,
    ) -> None:
        if not (np.isfinite(scale) and scale > 0):
            raise MoconError(f"{self.name} sampler: 'scale' must be a positive number, got {scale}")
        if not (np.isfinite(correlation) and 0.0 <= correlation < 1.0):
            raise MoconError(f"{self.name} sampler: 'correlation' must be in [0, 1), got {correlation}")
        if follow and correlation > 0:
            raise MoconError(f"{self.name} sampler: 'follow' (a random walk) excludes 'correlation'")
        self.lower, self.upper = correction_bounds() if bounds is None else bounds
        self.spread = float(scale) * (sampling_widths() if widths is None else np.asarray(widths, float))
        # weight of the previous correction in the mean, and the innovation's share of the spread
        self._carry = 1.0 if follow else float(correlation)
        self._innovation = self.spread * (1.0 if follow else float(np.sqrt(1.0 - correlation**2)))
        self._mean: np.ndarray | None = None

    @abstractmethod
    def _noise(self, rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
        """Unit-spread draws (uniform on [-1, 1] or standard normal) of ``shape``."""

    def _centre(self, k: int, reference: ReferenceFrame) -> np.ndarray:
        """(K, 1, 51) mean of the draws for K start states: zero, or ``rho`` (1 with ``follow``) times the
        correction that produced each start state."""
        if self._carry > 0 and reference.previous is not None and len(reference.previous) == k:
            return self._carry * np.asarray(reference.previous, dtype=np.float64)[:, None, :]
        return np.zeros((k, 1, NUM_ACTUATED_DOF))

    def propose(self, states, reference, n, rng):
        self._last_reference = reference
        k = states.shape[0]
        self._mean = self._centre(k, reference)
        x = self._mean + self._noise(rng, (k, n, NUM_ACTUATED_DOF)) * self._innovation
        return np.clip(x, self.lower, self.upper)

    def redraw(self, state_index, rng):
        mean = 0.0 if self._mean is None else self._mean[np.asarray(state_index), 0]
        x = mean + self._noise(rng, (len(state_index), NUM_ACTUATED_DOF)) * self._innovation
        return np.clip(x, self.lower, self.upper)


class UniformSampler(_WidthSampler):
    """Liu et al. 2010: ``dq ~ mu + U(-scale w, scale w)`` per coordinate, ``n`` per start state."""

    name = "uniform"

    def _noise(self, rng, shape):
        return rng.uniform(-1.0, 1.0, shape)


class CentredSampler(UniformSampler):
    """A refinement search's sampler (ours, :meth:`mocon.control.tracker.Tracker._refined`):
    ``dq_t ~ c_t + U(-scale w, scale w)`` about a given correction ``c_t`` per reference frame
    (``centres`` (T, 51); frames past its end take the last row), clipped to the bounds."""

    name = "refine"

    def __init__(self, centres: np.ndarray, scale: float, **kwargs: Any) -> None:
        super().__init__(scale, **kwargs)
        self.centres = np.asarray(centres, dtype=np.float64)
        if self.centres.ndim != 2 or self.centres.shape[1] != NUM_ACTUATED_DOF or not len(self.centres):
            raise MoconError(
                f"refine sampler: centres must be (T, {NUM_ACTUATED_DOF}), got {self.centres.shape}"
            )

    def _centre(self, k, reference):
        centre = self.centres[min(reference.index, len(self.centres) - 1)]
        return np.broadcast_to(centre, (k, 1, NUM_ACTUATED_DOF))


class GaussianSampler(_WidthSampler):
    """A fixed Gaussian ``dq ~ N(mu, diag(sigma^2))``, ``sigma = scale * w``, clipped to the bounds."""

    name = "gaussian"

    def _noise(self, rng, shape):
        return rng.normal(size=shape)


class CMAESSampler(Sampler):
    """Per-frame ``(mu_w, lambda)``-CMA-ES (pycma), one instance per start state, batched rounds."""

    name = "cmaes"

    def __init__(
        self,
        popsize: int = 6,
        generations: int = 30,
        sigma0: float = 0.1,
        warm_start: bool = True,
        bounds: tuple[np.ndarray, np.ndarray] | None = None,
        stds: np.ndarray | None = None,
    ) -> None:
        if popsize < 2 or generations < 1:
            raise MoconError(
                f"cmaes sampler: need popsize >= 2 and generations >= 1, got {popsize}, {generations}"
            )
        if not (np.isfinite(sigma0) and sigma0 > 0):
            raise MoconError(f"cmaes sampler: 'sigma0' must be positive, got {sigma0}")
        self.popsize, self.rounds = int(popsize), int(generations)
        self.sigma0, self.warm_start = float(sigma0), bool(warm_start)
        self.lower, self.upper = correction_bounds() if bounds is None else bounds
        # initial per-coordinate scale (times sigma0): the bound width, or the given widths
        self.stds = self.upper - self.lower if stds is None else np.asarray(stds, dtype=np.float64)
        self.free = (self.upper > self.lower) & (self.stds > 0)  # coordinates CMA-ES searches
        self._es: list[Any] = []
        self._round = 0
        self._frame: int | None = None
        self._asked: list[list[np.ndarray]] = []

    def reset(self) -> None:
        self._es, self._round, self._frame = [], 0, None

    def _embed(self, x: np.ndarray) -> np.ndarray:
        full = np.zeros(x.shape[:-1] + (NUM_ACTUATED_DOF,))
        full[..., self.free] = x
        return full

    def _start(self, k: int, reference: ReferenceFrame, rng: np.random.Generator) -> None:
        with warnings.catch_warnings():  # pycma warns that matplotlib is missing
            warnings.simplefilter("ignore")
            import cma  # pycma, imported lazily

        lo, hi = self.lower[self.free], self.upper[self.free]
        width = hi - lo
        self._es = []
        for i in range(k):
            x0 = np.zeros(lo.size)
            if self.warm_start and reference.previous is not None:
                prev = np.asarray(reference.previous[i], dtype=np.float64)[self.free]
                x0 = np.clip(prev, lo + 1e-3 * width, hi - 1e-3 * width)
            opts = {
                "popsize": self.popsize,
                "bounds": [lo, hi],
                "CMA_stds": self.stds[self.free],
                "verbose": -9,
                "seed": int(rng.integers(1, 2**31 - 1)),
                "maxiter": self.rounds + 1,
                "tolfun": 0,
                "tolx": 0,
                "tolfunhist": 0,
                "tolstagnation": 10**6,
                "tolflatfitness": 10**6,
                "verb_log": 0,
            }
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self._es.append(cma.CMAEvolutionStrategy(x0, self.sigma0, opts))
        self._round = 0

    def propose(self, states, reference, n, rng):
        k = states.shape[0]
        if self._frame != reference.index or self._round >= self.rounds or len(self._es) != k:
            self._start(k, reference, rng)
            self._frame = reference.index
        self._asked = [list(es.ask()) for es in self._es]
        x = np.asarray(self._asked)  # (K, popsize, free)
        self._round += 1
        return self._embed(x)

    def redraw(self, state_index, rng):
        out = []
        for i in state_index:
            x = self._es[int(i)].ask(1)[0]
            out.append(x)
        return self._embed(np.asarray(out).reshape(len(state_index), -1))

    def observe(self, corrections, losses):
        losses = np.asarray(losses, dtype=np.float64)
        for i, es in enumerate(self._es):
            f = losses[i].copy()
            ok = np.isfinite(f)
            worst = f[ok].max() if ok.any() else 0.0
            f[~ok] = worst + 1.0 + abs(worst)  # penalty for rollouts that stayed invalid
            xs = [np.asarray(c)[self.free] for c in corrections[i]]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                es.tell(xs, f.tolist())

    def best(self) -> np.ndarray:
        """(K, 51) best correction found so far per start state."""
        return self._embed(np.asarray([es.result.xbest for es in self._es]))


class ZeroSampler(Sampler):
    """No sampling: the reference pose itself is the PD target (one candidate per start state).

    The baseline the paper argues against ("the tracking always fails when directly applying the
    reference pose as the desired setpoint"); use with K = 1 and no restarts.
    """

    name = "none"
    refinable = False  # a refinement pass would sample corrections: no longer pure PD

    def propose(self, states, reference, n, rng):
        self._last_reference = reference
        return np.zeros((states.shape[0], 1, NUM_ACTUATED_DOF))


SAMPLERS = ("uniform", "gaussian", "cmaes", "none")


def default_sampler(fitted: bool = False) -> str:
    """The name of the sampler ``mocon track`` uses when none is given (``control.yaml``
    ``default_sampler``); ``fitted``: for a reference fitted from 2D keypoints, the one ``mocon capture``
    and ``demo`` use (``fitted.default_sampler``; it may be ``prior``, which ``mocon.prior`` provides)."""
    c = config.load("control")
    name = (c.get("fitted") or {}).get("default_sampler") if fitted else None
    return str(name or c["default_sampler"])


def fitted_config(c: dict[str, Any], section: str) -> dict[str, Any]:
    """``control.yaml``'s ``section`` (``weights`` or ``samplers``) for a reference fitted from 2D
    keypoints: ``fitted.<section>`` merged over it (:func:`mocon.config.merged`: a key it lacks is named)."""
    over = (c.get("fitted") or {}).get(section) or {}
    return config.merged(c[section], over, f"control config: fitted.{section}")


def make_sampler(name: str, overrides: dict[str, Any] | None = None, fitted: bool = False) -> Sampler:
    """A sampler by name with its settings from ``config/control.yaml`` (``samplers.<name>``; with
    ``fitted``, for a reference fitted from 2D keypoints, ``fitted.samplers.<name>`` in their place)."""
    c = config.load("control")
    cfg = dict((fitted_config(c, "samplers") if fitted else c["samplers"]).get(name, {}))
    cfg.update(overrides or {})
    if name in ("uniform", "gaussian"):
        cls = UniformSampler if name == "uniform" else GaussianSampler
        return cls(
            scale=float(cfg["scale"]),
            follow=bool(cfg.get("follow", False)),
            correlation=float(cfg.get("correlation", 0.0)),
        )
    if name == "none":
        return ZeroSampler()
    if name == "cmaes":
        spread = cfg.get("spread", "bounds")
        if spread not in ("bounds", "widths"):
            raise MoconError(f"cmaes sampler: 'spread' must be 'bounds' or 'widths', got {spread!r}")
        return CMAESSampler(
            popsize=int(cfg["popsize"]),
            generations=int(cfg["generations"]),
            sigma0=float(cfg["sigma0"]),
            warm_start=bool(cfg.get("warm_start", True)),
            stds=sampling_widths() if spread == "widths" else None,
        )
    raise MoconError(f"unknown sampler {name!r}; choose one of {', '.join(SAMPLERS)}")
