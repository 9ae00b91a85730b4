"""Sampling-based tracking of a reference motion with a beam of saved states (Liu et al. 2010, paper).

Per 30 Hz frame ``t`` (paper, "Motion capture with neural motion control"; supplement "Sampling
details"):

1. each of the K saved start states ``s^k_{t-1}`` gets ``n = N / K`` corrections from the sampler (an
   adaptive sampler runs several rounds), the target pose is ``q_bar = q~_t + dq`` (51-D axis-angle),
   and all ``K n`` candidates are simulated in one batched rollout (8 PD substeps at 240 Hz);
2. candidates are scored by ``L_sam`` (:mod:`mocon.control.losses`) against the reference frame, whose
   velocities come from finite differences of the 30 Hz reference; rollouts that blew up are redrawn at
   most ``max_resampling`` times; candidates that fell (root or head below a fraction of the reference
   height, mean joint error above a threshold) or drifted (root far from the reference root) are
   discarded;
3. the K lowest-loss survivors become the next start states (each remembers its parent).

When no candidate survives a frame, the search restarts ``restart_back`` frames earlier from the beam
saved there, with fresh samples (at most ``max_restarts`` times); a trial that runs out of restarts has
failed (supplement, "Success rate"). Several trials with different seeds give the success rate. The
output of a trial is the path of the saved end state with the least accumulated loss (the sum of L_sam
along its path, as in public SamCon), traced back through the parents, so it is one physically
simulated motion (not a per-frame argmin, which would jump between branches). A trial that tracked the
whole reference is then searched again around its own low-passed corrections (ours,
:meth:`Tracker._refined`), and that path is kept only at a lower mean L_sam.

The simulator enters through :class:`Dynamics` and the sampler through
:class:`mocon.control.samplers.Sampler`; the neural prior is such a sampler, handed in by the caller
(``control`` never imports ``prior``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from mocon import config
from mocon.body.skeleton import ANKLES, MOVABLE_SMPL, NUM_ACTUATED_DOF, NUM_KEYPOINTS, PARENTS
from mocon.control.grounding import MODES as GROUND_MODES
from mocon.control.grounding import (
    ground_states,
    move_ankles,
    planted_feet,
    support_offsets,
)
from mocon.control.losses import (
    FOOT_JOINTS,
    TERMS,
    Features,
    loss_sam,
    loss_terms,
    weights_from,
)
from mocon.control.samplers import CentredSampler, ReferenceFrame, Sampler, fitted_config
from mocon.errors import MoconError
from mocon.fileio import atomic_path
from mocon.formats.keypoints import KeypointTrack, read_keypoints
from mocon.kinematic.camera import Camera
from mocon.motion import Motion, low_pass
from mocon.sim.state import Q_DIM

HEAD = 15  # SMPL head joint


@dataclass
class Rollout:
    """Result of simulating B (start state, target) pairs for one sampling frame."""

    states: np.ndarray  # (B, 114) end states
    features: Features  # (B, ...) at the end of the frame
    contacts: np.ndarray  # (B, 2) left/right foot on the ground
    invalid: np.ndarray  # (B,) True where the rollout blew up


class Dynamics(Protocol):
    """What the tracker needs from a simulator backend (see :mod:`mocon.control.dynamics`)."""

    def reference_states(self, motion: Motion) -> np.ndarray:
        """(T, 114) character states of a motion (velocities by finite differences)."""

    def features(self, states: np.ndarray) -> Features:
        """Kinematic features (joints, CoM, velocities, keypoints) of (B, 114) states."""

    def rollout(
        self, states: np.ndarray, targets: np.ndarray, start_targets: np.ndarray | None = None
    ) -> Rollout:
        """Simulate (K, 114) start states under (K, m, 51) PD targets for one sampling frame; the
        K*m results in state-major order. With ``start_targets`` (K, 51), the targets in force when
        the frame starts, the PD target ramps linearly from them to ``targets`` over the frame."""

    def to_motion(self, states: np.ndarray, like: Motion) -> Motion:
        """A Motion (body pose per frame) from (T, 114) states, shape/fps/body model from ``like``."""


def _pair(value: Any, name: str) -> tuple[float, float]:
    """A config pair [full, none] of increasing numbers."""
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise MoconError(f"control.yaml {name} must be two numbers [full, none], got {value!r}") from None
    if not b > a >= 0:
        raise MoconError(f"control.yaml {name} must be [full, none] with 0 <= full < none, got {value!r}")
    return a, b


FLAT_FEET_MODES = ("none", "keep", "replace")  # TrackSettings.flat_stance_feet


@dataclass
class TrackSettings:
    """Search settings; defaults from ``config/control.yaml``."""

    num_samples: int = 1000  # N per frame, spread over the K start states
    num_saved: int = 20  # K
    max_resampling: int = 100
    weights: dict[str, float] = field(default_factory=dict)
    # with a camera, a person smaller in the image than far_max_scale (median px/m at the reference
    # root) is tracked with these weights in place of those of `weights` (a fitted reference's only)
    far_weights: dict[str, float] = field(default_factory=dict)
    far_max_scale: float = 0.0
    root_height_ratio: float = 0.6
    head_height_ratio: float = 0.6
    max_joint_error: float = 0.35
    max_root_distance: float = 0.5
    restart_back: int = 5
    max_restarts: int = 10
    max_resets: int = 0  # times a trial out of restarts goes on from the reference's state (0: it fails)
    sampling_hz: float = 30.0
    target_lead: float = 0.0  # s: PD target = q~_t (+) lead * qdot~_t (velocity feed-forward), 0 = paper
    ground_reference: str = "none"  # none | clip | stance: set the reference's feet on flat ground
    ground_max_height: float = 0.08  # m, stance grounding: a planted foot is at most this high ...
    ground_max_speed: float = 0.6  # m/s, ... and slower than this (mocon.control.grounding)
    planted_max_height: float = 0.02  # m: a reference foot this low ...
    planted_max_speed: float = 0.2  # m/s: ... and this slow is planted (foot_slide term)
    support_feet: bool = False  # put slow near-ground reference feet on the ground by leg IK
    support_height: tuple[float, float] = (0.03, 0.06)  # m: moved fully below, not at all above
    support_speed: tuple[float, float] = (0.3, 0.6)  # m/s: likewise for the ankle's speed
    support_sigma: float = 1.0  # frames: Gaussian smoothing of the offsets
    escalate_restarts: bool = False  # repeated failures at the same frame restart further back
    smooth_reference: float = 0.0  # s: Gaussian low-pass of the reference before tracking (0: none)
    smooth_depth: float = 0.0  # s: further low-pass of the root along the camera's ground axis (0: none)
    ramp_targets: bool = False  # PD target ramped over each frame from the previous one (else held)
    flat_stance_feet: str = "none"  # none | keep | replace: planted feet's ankle targets (flat_ankle_targets)
    initial_com_window: float = 0.0  # s: start at the reference CoM's mean velocity over this (0: its own)
    lookahead_frames: int = 0  # frames the best candidates are rolled on before selection (0: greedy)
    lookahead_per_saved: int = 3  # the frame's best lookahead_per_saved * K candidates are rolled on
    lookahead_weight: float = 1.0  # weight of their summed L_sam over the lookahead frames
    refine_passes: int = 0  # searches around the best path's low-passed corrections (Tracker._refined)
    refine_scale: float = 0.3  # their box: this times the sampling widths
    refine_sigma: float = 1.5  # frames: the Gaussian low-pass of the corrections they centre on
    refine_max_restarts: int = 2  # a pass out of these restarts is dropped (max_restarts for the first)

    @classmethod
    def from_config(cls, fitted: bool = False, **overrides: Any) -> TrackSettings:
        """Settings from ``config/control.yaml`` with ``overrides``; ``fitted``: the reference was fitted
        to 2D keypoints (``mocon capture``, the evaluation's fitted references), so it is low-passed by
        ``smooth_fitted_reference`` instead of ``smooth_reference`` (a fit jitters), and its root along the
        camera's ground axis by ``smooth_fitted_depth`` (the monocular depth jitters most), and its
        L_sam weights are those of ``weights`` with ``fitted.weights`` in their place (and
        ``fitted.far.weights`` for a person smaller in the image than ``fitted.far.max_scale``)."""
        c = config.load("control")
        weights = fitted_config(c, "weights") if fitted else c["weights"]
        far = c["fitted"]["far"] if fitted else {"weights": {}, "max_scale": 0.0}
        where = "control config: fitted.far.weights"
        far_weights = weights_from(config.merged(weights, far["weights"], where))
        s = cls(
            num_samples=int(c["num_samples"]),
            num_saved=int(c["num_saved"]),
            max_resampling=int(c["max_resampling"]),
            weights=weights_from(weights),
            far_weights={k: far_weights[k] for k in far["weights"]},
            far_max_scale=float(far["max_scale"]),
            root_height_ratio=float(c["fall"]["root_height_ratio"]),
            head_height_ratio=float(c["fall"]["head_height_ratio"]),
            max_joint_error=float(c["fall"]["max_joint_error"]),
            max_root_distance=float(c["drift"]["max_root_distance"]),
            restart_back=int(c["restart_back"]),
            max_restarts=int(c["max_restarts"]),
            max_resets=int(c["max_resets"]),
            sampling_hz=float(c["sampling_hz"]),
            target_lead=float(c.get("target_lead", 0.0)),
            ground_reference=c["ground_reference"],  # validate() turns YAML true/false into a mode
            ground_max_height=float(c["grounding"]["max_height"]),
            ground_max_speed=float(c["grounding"]["max_speed"]),
            planted_max_height=float(c["planted"]["max_height"]),
            planted_max_speed=float(c["planted"]["max_speed"]),
            support_feet=bool(c["support_feet"]),
            support_height=_pair(c["support"]["height"], "support.height"),
            support_speed=_pair(c["support"]["speed"], "support.speed"),
            support_sigma=float(c["support"]["sigma"]),
            escalate_restarts=bool(c.get("escalate_restarts", False)),
            smooth_reference=float(c["smooth_fitted_reference" if fitted else "smooth_reference"]),
            smooth_depth=float(c["smooth_fitted_depth"]) if fitted else 0.0,
            ramp_targets=bool(c["ramp_targets"]),
            flat_stance_feet=str(c.get("flat_stance_feet", "none")),
            initial_com_window=float(c["initial_com_window"]),
            lookahead_frames=int(c["lookahead"]["frames"]),
            lookahead_per_saved=int(c["lookahead"]["per_saved"]),
            lookahead_weight=float(c["lookahead"]["weight"]),
            refine_passes=int(c["refine"]["passes"]),
            refine_scale=float(c["refine"]["scale"]),
            refine_sigma=float(c["refine"]["sigma"]),
            refine_max_restarts=int(c["refine"]["max_restarts"]),
        )
        for k, v in overrides.items():
            if v is None:
                continue
            if not hasattr(s, k):
                raise MoconError(f"unknown tracking setting {k!r}")
            setattr(s, k, v)
        s.validate()
        return s

    def validate(self) -> None:
        if self.num_saved < 1:
            raise MoconError(f"K (saved states) must be >= 1, got {self.num_saved}")
        if self.num_samples < self.num_saved:
            raise MoconError(f"N (samples per frame) must be >= K={self.num_saved}, got {self.num_samples}")
        for name, value in (("target_lead", self.target_lead), ("smooth_fitted_depth", self.smooth_depth),
                            ("initial_com_window", self.initial_com_window)):  # fmt: skip
            if not (np.isfinite(value) and value >= 0):
                raise MoconError(f"{name} must be a number >= 0 (seconds), got {value}")
        if self.lookahead_frames < 0:
            raise MoconError(f"lookahead.frames must be >= 0, got {self.lookahead_frames}")
        if self.lookahead_per_saved < 1:
            raise MoconError(f"lookahead.per_saved must be >= 1, got {self.lookahead_per_saved}")
        if not (np.isfinite(self.lookahead_weight) and self.lookahead_weight >= 0):
            raise MoconError(f"lookahead.weight must be a number >= 0, got {self.lookahead_weight}")
        if self.refine_passes < 0 or self.refine_max_restarts < 0:
            raise MoconError(
                f"refine.passes and refine.max_restarts must be >= 0, got {self.refine_passes}, "
                f"{self.refine_max_restarts}"
            )
        for name, value in (("refine.scale", self.refine_scale), ("refine.sigma", self.refine_sigma)):
            if not (np.isfinite(value) and value >= 0):
                raise MoconError(f"{name} must be a number >= 0, got {value}")
        if self.refine_passes and not self.refine_scale > 0:
            raise MoconError(f"refine.scale must be > 0 when refine.passes > 0, got {self.refine_scale}")
        if self.restart_back < 1 or self.max_restarts < 0 or self.max_resets < 0:
            raise MoconError("restart_back must be >= 1, max_restarts and max_resets >= 0")
        self.ground_reference = _ground_mode(self.ground_reference)
        if self.ground_reference not in GROUND_MODES:
            raise MoconError(
                f"ground_reference must be one of {', '.join(GROUND_MODES)}, got {self.ground_reference!r}"
            )
        if self.flat_stance_feet not in FLAT_FEET_MODES:
            raise MoconError(
                f"flat_stance_feet must be one of {', '.join(FLAT_FEET_MODES)}, got {self.flat_stance_feet!r}"
            )

    @property
    def per_state(self) -> int:
        return max(1, int(round(self.num_samples / self.num_saved)))


@dataclass
class Keypoints2D:
    """2D detections per frame of the reference: (T, 17, 2) pixels and (T, 17) confidences."""

    xy: np.ndarray
    conf: np.ndarray

    @classmethod
    def from_track(cls, track: KeypointTrack) -> Keypoints2D:
        """The pixels and confidences of a :class:`~mocon.formats.keypoints.KeypointTrack`."""
        return cls(track.keypoints[..., :2], track.keypoints[..., 2])

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Keypoints2D:
        """Any keypoint file :func:`mocon.formats.keypoints.read_keypoints` reads (JSON formats, npz, npy)."""
        return cls.from_track(read_keypoints(path))

    def resample(self, src_fps: float, fps: float, n_out: int) -> Keypoints2D:
        """Linear interpolation in time (missing detections stay missing at their nearest frames)."""
        t_src = np.arange(self.xy.shape[0]) / src_fps
        t_out = np.arange(n_out) / fps
        if self.xy.shape[0] == 1:
            return Keypoints2D(np.repeat(self.xy, n_out, 0), np.repeat(self.conf, n_out, 0))
        flat = self.xy.reshape(self.xy.shape[0], -1)
        xy = np.stack([np.interp(t_out, t_src, flat[:, i]) for i in range(flat.shape[1])], axis=1)
        conf = np.stack([np.interp(t_out, t_src, self.conf[:, i]) for i in range(NUM_KEYPOINTS)], axis=1)
        return Keypoints2D(xy.reshape(n_out, NUM_KEYPOINTS, 2), conf)


def prepare_reference(
    motion: Motion, fps: float = 30.0, keypoints: Keypoints2D | None = None
) -> tuple[Motion, Keypoints2D | None]:
    """The reference at the sampling rate, checked; keypoints (one per reference frame) resampled alike."""
    motion.validate()
    if motion.num_frames < 2:
        raise MoconError(f"{motion.source}: a reference needs at least 2 frames, got {motion.num_frames}")
    if keypoints is not None:
        if keypoints.xy.shape[0] != motion.num_frames:
            raise MoconError(
                f"keypoints have {keypoints.xy.shape[0]} frames but the reference {motion.source} has "
                f"{motion.num_frames}: they must be one per reference frame"
            )
        if keypoints.conf.shape != keypoints.xy.shape[:2]:
            raise MoconError(
                f"keypoint confidences must be {keypoints.xy.shape[:2]}, got {keypoints.conf.shape}"
            )
    ref = motion if abs(motion.fps - fps) < 1e-9 else motion.resample(fps)
    kp = None if keypoints is None else keypoints.resample(motion.fps, fps, ref.num_frames)
    return ref, kp


@dataclass
class Beam:
    """The K saved states after one frame, with what produced them."""

    states: np.ndarray  # (K, 114)
    parents: np.ndarray  # (K,) index into the previous frame's beam
    corrections: np.ndarray  # (K, 51)
    losses: np.ndarray  # (K,)
    terms: np.ndarray  # (K, len(TERMS))
    contacts: np.ndarray  # (K, 2)
    path_costs: np.ndarray  # (K,) sum of the losses along each state's path from frame 0


@dataclass
class TrialResult:
    success: bool
    frames_done: int  # frames reached (the reference has T frames; success = T)
    restarts: int
    states: np.ndarray  # (F, 114) traced-back trajectory, frame 0 = the reference's first state
    diagnostics: dict[str, np.ndarray]  # per frame: each term, loss, best_loss, contacts, ...
    seed: int
    # (F, 51) the correction dq of each traced frame (frame 0: zeros), so the path can be replayed:
    # PD target base_t + dq_t (ramped from base_t-1 + dq_t-1); None for trials saved without them
    corrections: np.ndarray | None = None
    passes: int = 1  # the search whose path this is: 1 the first, 1 + p refinement pass p (Tracker._refined)

    @property
    def mean_loss(self) -> float:
        loss = self.diagnostics["loss"][1:]
        return float(np.mean(loss)) if loss.size else 0.0

    @property
    def resets(self) -> list[int]:
        """The frames at which the trial went on from the reference's state (TrackSettings.max_resets)."""
        return np.flatnonzero(self.diagnostics.get("reset", np.zeros(0))).tolist()


@dataclass
class TrackResult:
    motion: Motion  # the physical motion of the best trial
    best: TrialResult
    trials: list[TrialResult]

    @property
    def success_rate(self) -> float:
        return float(np.mean([t.success for t in self.trials])) if self.trials else 0.0


class Tracker:
    """Tracks a reference motion through a :class:`Dynamics` backend with a :class:`Sampler`."""

    def __init__(
        self,
        dynamics: Dynamics,
        sampler: Sampler,
        settings: TrackSettings | None = None,
        camera: Camera | None = None,
    ) -> None:
        self.dyn = dynamics
        self.sampler = sampler
        self.settings = settings or TrackSettings.from_config()
        if not self.settings.weights:
            self.settings.weights = weights_from(config.load("control")["weights"])
        self.camera = camera
        self.refining = 0  # the refinement pass being searched (0: a trial's first search), for progress

    # ----------------------------------------------------------------------------------- reference
    def setup(self, motion: Motion, keypoints: Keypoints2D | None) -> None:
        """Prepare ``motion`` (and its keypoints) for :meth:`run_trial`: 30 Hz, states, grounding, targets."""
        if keypoints is not None and self.camera is None:
            raise MoconError("2D keypoints need a camera (--camera CAMERA.json)")
        self.ref, self.kp = prepare_reference(motion, self.settings.sampling_hz, keypoints)
        self.ref_input = self.ref  # at the sampling rate, before smoothing
        self.ref = self.ref.smoothed(self.settings.smooth_reference)
        if self.camera is not None:
            self.ref = self.ref.smoothed_along(self.camera.ground_axis(), self.settings.smooth_depth)
        self._ground(motion.source)
        # what the tracking is measured against: the reference before its feet are supported
        self.clip_feat = self.dyn.features(self.ref_states)
        s = self.settings
        lows = self.dyn.foot_lows(self.ref_states) if hasattr(self.dyn, "foot_lows") else None
        if s.support_feet and lows is not None:
            ankles = self.clip_feat.joints[:, list(ANKLES)]
            dz = support_offsets(
                lows, ankles, s.sampling_hz, s.support_height, s.support_speed, s.support_sigma
            )
            offsets = np.zeros(ankles.shape)
            offsets[..., 2] = dz
            self.ref = move_ankles(self.ref, self.dyn.character.rest_joints, offsets)
            self._ground(motion.source)
            lows = self.dyn.foot_lows(self.ref_states)
        self.base_targets = lead_targets(self.ref_states, s.target_lead)
        self.ref_feat = self.dyn.features(self.ref_states)
        self.planted = np.zeros((self.ref.num_frames, 2), dtype=bool)  # (T, 2) feet kept in place
        if lows is not None:
            feet = self.ref_feat.joints[:, np.array(FOOT_JOINTS)]  # (T, 2, 2, 3)
            self.planted = planted_feet(lows, feet, s.sampling_hz, s.planted_max_height, s.planted_max_speed)
        self.num_frames = self.ref.num_frames
        # L_reproj's image scale per frame: at the reference root
        self.px_per_m = (self.camera.pixels_per_metre(self.ref_feat.joints[:, 0]) if self.camera is not None
                         else np.ones(self.num_frames))  # fmt: skip
        window = max(1, int(round(s.initial_com_window * s.sampling_hz)))
        self.initial_state = initial_state(self.ref_states[0], self.ref_feat.com_vel, window)
        far = self.camera is not None and float(np.median(self.px_per_m)) < s.far_max_scale
        self.weights = {**s.weights, **s.far_weights} if far else dict(s.weights)

    def _ground(self, source: str) -> None:
        """Character states of ``self.ref``, set on the ground (``ground_shift``: the (T,) metres added
        to the root height)."""
        self.ref_states = self.dyn.reference_states(self.ref)
        if not np.isfinite(self.ref_states).all():
            raise MoconError(f"{source}: the reference gives non-finite character states")
        self.ground_shift = np.zeros(self.ref.num_frames)
        if hasattr(self.dyn, "foot_lows"):  # a backend that can tell where its feet are
            s = self.settings
            self.ref_states, self.ground_shift = ground_states(
                self.dyn, self.ref_states, s.ground_reference, s.ground_max_height,
                s.ground_max_speed, s.sampling_hz,
            )  # fmt: skip

    # -------------------------------------------------------------------------------------- scoring
    def _score(
        self, t: int, roll: Rollout, start: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(L_sam (B,), terms (B, T), failed (B,)) of candidates at frame t from start joints ``start``
        (B, 24, 3); inf where invalid/failed."""
        s = self.settings
        ref = self.ref_feat[t]
        kp2 = conf = None
        if self.kp is not None:
            kp2, conf = self.kp.xy[t], self.kp.conf[t]
        terms = loss_terms(
            roll.features, ref, kp2, conf, self.camera, start, self.planted[t], float(self.px_per_m[t])
        )
        loss = loss_sam(terms, self.weights)
        f = roll.features
        root_ok = f.joints[:, 0, 2] >= s.root_height_ratio * ref.joints[0, 2]
        head_ok = f.joints[:, HEAD, 2] >= s.head_height_ratio * ref.joints[HEAD, 2]
        err = np.linalg.norm(f.joints - ref.joints[None], axis=-1).mean(axis=1)
        drift = np.linalg.norm(f.joints[:, 0, :2] - ref.joints[None, 0, :2], axis=-1)
        failed = ~(root_ok & head_ok & (err <= s.max_joint_error) & (drift <= s.max_root_distance))
        bad = roll.invalid | ~np.isfinite(loss)
        loss = np.where(bad | failed, np.inf, loss)
        return loss, np.stack([terms[k] for k in TERMS], axis=1), failed & ~bad

    def pd_targets(
        self, states: np.ndarray, corr: np.ndarray, t: int, previous: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The PD targets of candidates (K, m, 51) ``corr`` at frame ``t`` from start states (K, 114)
        reached with corrections ``previous`` (K, 51): (targets (K, m, 51) ``q_bar_t = base_t + dq``,
        with ``flat_stance_feet``'s ankles, and the (K, 51) targets ``base_{t-1} + dq_{t-1}`` they are
        ramped from with ``ramp_targets``, else None: held over the frame)."""
        start = self.base_targets[t - 1][None] + previous if self.settings.ramp_targets else None
        target = self.base_targets[t][None, None] + corr
        mode = self.settings.flat_stance_feet
        if mode != "none" and self.planted[t].any():
            ref, planted = self.ref_states[t], self.planted[t]
            target = flat_ankle_targets(target, corr, states, ref, planted, mode == "keep")
        return target, start

    def _simulate(self, states: np.ndarray, corr: np.ndarray, t: int, previous: np.ndarray) -> Rollout:
        """Candidates (K, m, 51) ``corr`` simulated over frame ``t`` (:meth:`pd_targets`)."""
        return self.dyn.rollout(states, *self.pd_targets(states, corr, t, previous))

    def step(self, beam: Beam, t: int, rng: np.random.Generator, first: bool = False) -> Beam | None:
        """Search frame ``t`` from the saved ``beam``; the next beam, or None when every candidate failed."""
        s = self.settings
        kb = beam.states.shape[0]
        ref = ReferenceFrame(
            index=t,
            pose=self.ref_states[t, 6:57],
            state=self.ref_states[t],
            previous=None if first else beam.corrections,
        )
        start = self.dyn.features(beam.states).joints  # (K, 24, 3)
        pool: list[tuple[np.ndarray, ...]] = []
        for _ in range(self.sampler.rounds):
            corr = self.sampler.propose(beam.states, ref, s.per_state, rng)
            k, m, _ = corr.shape
            if k != kb:
                raise MoconError(f"sampler {self.sampler.name!r} returned {k} start states, expected {kb}")
            roll = self._simulate(beam.states, corr, t, beam.corrections)
            loss, terms, _ = self._score(t, roll, np.repeat(start, m, axis=0))
            loss, terms = loss.reshape(k, m), terms.reshape(k, m, -1)
            # redraw candidates whose rollout blew up (pycma-style rejection sampling)
            for _ in range(s.max_resampling):
                inv = roll.invalid.reshape(k, m)
                if not inv.any():
                    break
                ki, mi = np.nonzero(inv)
                fresh = self.sampler.redraw(ki, rng)
                corr = corr.copy()
                corr[ki, mi] = fresh
                sub = self._simulate(beam.states[ki], fresh[:, None], t, beam.corrections[ki])
                sl, st, _ = self._score(t, sub, start[ki])
                flat = ki * m + mi
                roll = _merge(roll, sub, flat)
                loss[ki, mi], terms[ki, mi] = sl, st
            self.sampler.observe(corr, loss)
            parents = np.repeat(np.arange(k), m)
            pool.append((loss.reshape(-1), terms.reshape(k * m, -1), corr.reshape(k * m, -1), parents, roll))
        loss = np.concatenate([p[0] for p in pool])
        if not np.isfinite(loss).any():
            return None
        states = np.concatenate([p[4].states for p in pool])
        contacts = np.concatenate([p[4].contacts for p in pool])
        terms = np.concatenate([p[1] for p in pool])
        corr = np.concatenate([p[2] for p in pool])
        parents = np.concatenate([p[3] for p in pool])
        # keep K states: with fewer survivors, the best ones are repeated
        order = np.resize(self._select(t, loss, states, corr), s.num_saved)
        return Beam(
            states[order], parents[order], corr[order], loss[order], terms[order], contacts[order],
            beam.path_costs[parents[order]] + loss[order],
        )

    def _select(self, t: int, loss: np.ndarray, states: np.ndarray, corr: np.ndarray) -> np.ndarray:
        """Indices of the (at most K) candidates saved at frame ``t``, best first, from their losses (C,)
        (inf: failed), end states (C, 114) and corrections (C, 51).

        Greedy (the paper, Liu et al. 2010): the K lowest ``L_sam_t``. With ``lookahead_frames`` H > 0,
        the M = ``lookahead_per_saved`` K lowest are rolled on H frames with their correction held (PD
        targets ``base_{t+h} + dq``, :meth:`_simulate`) and ranked by

            L_sam_t + lookahead_weight * sum_{h=1..H} L_sam_{t+h},

        those that fail within the H frames after all that do not (in their greedy order): a state whose
        loss is low now but that is losing its balance or drifting shows it a few frames on."""
        s = self.settings
        ok = np.isfinite(loss)
        greedy = np.argsort(loss, kind="stable")[: int(ok.sum())]
        horizon = min(s.lookahead_frames, self.num_frames - 1 - t)
        if horizon <= 0 or len(greedy) <= s.num_saved:
            return greedy[: s.num_saved]
        cand = greedy[: s.lookahead_per_saved * s.num_saved]
        ahead = self._lookahead_cost(t, states[cand], corr[cand], horizon)
        total = loss[cand] + s.lookahead_weight * ahead
        # stable: the failed ones (inf, or nan at weight 0) tie last and keep their greedy order
        order = np.argsort(np.where(np.isfinite(total), total, np.inf), kind="stable")
        return cand[order][: s.num_saved]

    def _lookahead_cost(self, t: int, states: np.ndarray, corr: np.ndarray, horizon: int) -> np.ndarray:
        """(M,) sum of ``L_sam`` over frames ``t+1 .. t+horizon`` of (M, 114) ``states`` rolled on with
        their corrections ``corr`` (M, 51) held; inf for those that fail (fall, drift, blow up)."""
        cost = np.zeros(len(states))
        start = self.dyn.features(states).joints
        for h in range(1, horizon + 1):
            roll = self._simulate(states, corr[:, None], t + h, corr)
            loss, _, _ = self._score(t + h, roll, start)
            cost += loss
            states, start = roll.states, roll.features.joints
        return cost

    # ------------------------------------------------------------------------------------- a trial
    def initial_beam(self) -> Beam:
        k = self.settings.num_saved
        return Beam(
            states=np.repeat(self.initial_state[None], k, axis=0),
            parents=np.zeros(k, dtype=int),
            corrections=np.zeros((k, NUM_ACTUATED_DOF)),
            losses=np.zeros(k),
            terms=np.zeros((k, len(TERMS))),
            contacts=np.zeros((k, 2), dtype=bool),
            path_costs=np.zeros(k),
        )

    def reset_beam(self, t: int, previous: Beam) -> Beam:
        """The beam of frame ``t`` that goes on from the reference's state there (as a trial starts,
        :func:`initial_state`), continuing the least-cost path of ``previous``."""
        k = self.settings.num_saved
        window = max(1, int(round(self.settings.initial_com_window * self.settings.sampling_hz)))
        state = initial_state(self.ref_states[t], self.ref_feat.com_vel[t:], window)
        best = int(np.argmin(previous.path_costs))
        return Beam(
            states=np.repeat(state[None], k, axis=0),
            parents=np.full(k, best),
            corrections=np.zeros((k, NUM_ACTUATED_DOF)),
            losses=np.zeros(k),
            terms=np.zeros((k, len(TERMS))),
            contacts=np.zeros((k, 2), dtype=bool),
            path_costs=np.full(k, previous.path_costs[best]),
        )

    def run_trial(
        self,
        seed: int,
        progress: Callable[[int, int], None] | None = None,
        checkpoint: Callable[[TrialState], None] | None = None,
        resume: TrialState | None = None,
    ) -> TrialResult:
        """One trial from frame 0 (or from ``resume``), restarting on failure; the traced-back result.

        A trial out of restarts fails, or with ``max_resets`` left goes on from the reference's state at
        the frame that failed (:meth:`reset_beam`; each stretch between resets has ``max_restarts``):
        the output then covers the whole reference, with the reset frames in its diagnostics, and the
        trial does not count as a success."""
        st = resume or self._new_trial(seed, seed)
        result = self._search(st, progress, checkpoint, self.settings.max_restarts, self.settings.max_resets)
        return self._refined(result, progress) if result.success and self.sampler.refinable else result

    def _refined(self, result: TrialResult, progress: Callable[[int, int], None] | None) -> TrialResult:
        """``result`` improved by ``refine_passes`` more searches (ours), each sampling around the
        corrections of the best path so far, low-passed over time:

            dq_t ~ c_t + U(-a w, a w),    c = G_sigma * dq^best,    a = ``refine_scale``,

        ``w`` the sampling widths, ``G_sigma`` a Gaussian of ``refine_sigma`` frames. A pass's path replaces
        the best only when it tracks the whole reference at a lower mean L_sam (the search's own objective,
        no ground truth), so a pass can only keep or lower it. The first search kicks every PD target by a
        fresh draw of the whole box 30 times a second; the low-passed centre keeps what the path needed
        over several frames without that jitter, and the narrow box finds the frame's correction near it."""
        s, sampler = self.settings, self.sampler
        try:
            for p in range(s.refine_passes):
                centres = result.corrections
                if s.refine_sigma > 0:
                    centres = low_pass(centres, s.refine_sigma)
                self.sampler, self.refining = CentredSampler(centres, s.refine_scale), p + 1
                st = self._new_trial(result.seed, [result.seed, p + 1])
                if progress:
                    progress(1, self.num_frames)
                candidate = self._search(st, progress, None, s.refine_max_restarts, max_resets=0)
                if candidate.success and candidate.mean_loss < result.mean_loss:
                    candidate.restarts += result.restarts
                    candidate.passes = p + 2
                    result = candidate
        finally:
            self.sampler, self.refining = sampler, 0
        return result

    def _new_trial(self, seed: int, entropy: int | list[int]) -> TrialState:
        """A search from the initial beam, its generator seeded by ``entropy``."""
        rng = np.random.default_rng(entropy).bit_generator.state
        return TrialState(seed=seed, beams=[self.initial_beam()], restarts=0, rng=rng)

    def _search(
        self,
        st: TrialState,
        progress: Callable[[int, int], None] | None,
        checkpoint: Callable[[TrialState], None] | None,
        max_restarts: int,
        max_resets: int,
    ) -> TrialResult:
        """Search on from ``st`` to the last frame or out of ``max_restarts`` restarts per stretch between
        resets and out of ``max_resets`` resets; the traced result."""
        s = self.settings
        rng = np.random.default_rng()
        rng.bit_generator.state = st.rng
        self.sampler.reset()
        t = len(st.beams)
        failed = False
        furthest, streak = t, 0  # frame reached, restarts since it was last passed
        while t < self.num_frames:
            nxt = self.step(st.beams[-1], t, rng, first=(t == st.first_searched))
            if nxt is None and st.restarts >= max_restarts * (len(st.resets) + 1):  # out of restarts
                if len(st.resets) >= max_resets:
                    failed = True
                    break
                st.resets.append(t)
                nxt = self.reset_beam(t, st.beams[-1])
                self.sampler.reset()
            if nxt is None:
                st.restarts += 1
                # a failure often starts frames before it shows (a slow loss of balance): each
                # restart that did not get past the furthest frame reached goes back further
                streak = streak + 1 if t <= furthest else 1
                furthest = max(furthest, t)
                back = max(st.first_searched, t - s.restart_back * (streak if s.escalate_restarts else 1))
                del st.beams[back:]
                self.sampler.reset()
                t = back
                if progress:
                    progress(t, self.num_frames)
                continue
            st.beams.append(nxt)
            t += 1
            st.rng = rng.bit_generator.state
            if progress:
                progress(t, self.num_frames)
            if checkpoint:
                checkpoint(st)
        st.rng = rng.bit_generator.state
        return self._trace(st, success=not failed and not st.resets)

    def _trace(self, st: TrialState, success: bool) -> TrialResult:
        beams = st.beams
        f = len(beams)
        # the path of least accumulated cost (public SamCon), not the last frame's best state
        idx = int(np.argmin(beams[-1].path_costs))
        path = np.empty(f, dtype=int)
        for t in range(f - 1, -1, -1):
            path[t] = idx
            idx = int(beams[t].parents[idx])
        states = np.stack([beams[t].states[path[t]] for t in range(f)])
        diag: dict[str, np.ndarray] = {
            "frame": np.arange(f),
            "loss": np.array([beams[t].losses[path[t]] for t in range(f)]),
            "best_loss": np.array([beams[t].losses.min() for t in range(f)]),
        }
        terms = np.stack([beams[t].terms[path[t]] for t in range(f)])
        for i, name in enumerate(TERMS):
            diag[f"L_{name}"] = terms[:, i]
        contacts = np.stack([beams[t].contacts[path[t]] for t in range(f)])
        diag["contact_left"], diag["contact_right"] = contacts[:, 0], contacts[:, 1]
        corrections = np.stack([beams[t].corrections[path[t]] for t in range(f)])
        diag["correction_norm"] = np.linalg.norm(corrections, axis=1)
        diag["reset"] = np.isin(np.arange(f), st.resets)
        return TrialResult(success, f, st.restarts, states, diag, st.seed, corrections)

    def track(
        self,
        motion: Motion,
        keypoints: Keypoints2D | None = None,
        trials: int = 1,
        seed: int = 0,
        progress: Callable[[int, int], None] | None = None,
    ) -> TrackResult:
        """Track ``motion`` in ``trials`` independent trials; the best successful one is the output."""
        self.setup(motion, keypoints)
        results = [self.run_trial(seed + i, progress) for i in range(trials)]
        return self.finish(results)

    def finish(self, results: list[TrialResult]) -> TrackResult:
        best = min(results, key=lambda r: (not r.success, -r.frames_done, len(r.resets), r.mean_loss))
        out = self.dyn.to_motion(best.states, self.ref)
        out.contacts = np.stack([best.diagnostics["contact_left"], best.diagnostics["contact_right"]], 1)
        out.source = f"tracked:{self.ref.source}"
        return TrackResult(out, best, results)


BEAM_FIELDS = ("states", "parents", "corrections", "losses", "terms", "contacts", "path_costs")


@dataclass
class TrialState:
    """A trial in progress: the beams of the frames done, the restarts used and the generator state."""

    seed: int
    beams: list[Beam]
    restarts: int
    rng: dict[str, Any]
    resets: list[int] = field(default_factory=list)  # frames at which the trial went on from the reference

    @property
    def first_searched(self) -> int:
        """The first frame searched since the start or the last reset (restarts go no further back)."""
        return 1 + (self.resets[-1] if self.resets else 0)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Atomically write the state (npz; the generator state as JSON text)."""
        arrays: dict[str, np.ndarray] = {
            "seed": np.array(self.seed),
            "restarts": np.array(self.restarts),
            "rng": np.array(json.dumps(self.rng)),
            "resets": np.array(self.resets, dtype=int),
        }
        for name in BEAM_FIELDS:
            arrays[name] = np.stack([getattr(b, name) for b in self.beams])
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> TrialState:
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
        missing = [n for n in BEAM_FIELDS if n not in d]
        if missing or d["terms"].shape[-1] != len(TERMS):
            raise MoconError(
                f"{path}: a checkpoint of another version (missing {', '.join(missing) or 'loss terms'}); "
                "delete the checkpoint folder to start the tracking afresh"
            )
        beams = [Beam(*(d[n][i] for n in BEAM_FIELDS)) for i in range(d["states"].shape[0])]
        resets = d["resets"].astype(int).tolist() if "resets" in d else []
        return cls(int(d["seed"]), beams, int(d["restarts"]), json.loads(str(d["rng"])), resets)


def _ground_mode(value: Any) -> str:
    """``ground_reference`` as a mode name (YAML true / false mean ``clip`` / ``none``)."""
    if isinstance(value, bool):
        return "clip" if value else "none"
    return str(value)


def initial_state(state: np.ndarray, com_vel: np.ndarray, frames: int) -> np.ndarray:
    """The character's start state: the reference's first ``state`` (114,) with the root's horizontal
    velocity offset by ``v_bar - v_0``, ``v_bar`` the mean of the reference CoM's horizontal velocities
    ``com_vel`` (T, 3) over its first ``frames`` frames and ``v_0`` the first one.

    A root velocity offset moves every body alike (the joint velocities are local), so the CoM starts at
    ``v_bar`` exactly. The reference's velocities are finite differences of its poses, and their CoM part
    need not be a momentum the body keeps: edited clips straighten the root's path (the DeepMimic run's
    root never moves sideways while its limbs carry the CoM at 0.15 m/s), and the tracker has no term
    that brings a drifting body back (every position term but ``tra_root`` is relative), so such a
    first-frame velocity becomes a drift. ``frames`` <= 1 keeps the reference's own.
    """
    out = np.array(state, dtype=np.float64, copy=True)
    n = min(int(frames), len(com_vel))
    if n > 1:
        out[Q_DIM : Q_DIM + 2] += com_vel[:n, :2].mean(axis=0) - com_vel[0, :2]
    return out


def lead_targets(states: np.ndarray, lead: float) -> np.ndarray:
    """(T, 51) PD targets of the reference states (T, 114): each joint's reference rotation followed by
    ``lead`` seconds of its reference angular velocity (local frame), ``R(q~) exp(lead w~)``.

    A PD controller ``Kp (q_bar - q) - Kd w`` that is to pass through ``q~`` with velocity ``w~`` lags
    by ``(Kd / Kp) w~`` with ``q_bar = q~``; with ``lead = Kd / Kp`` (0.1 s for every joint of the
    paper's table) the damping is fed forward and the lag disappears. ``lead = 0``: ``q_bar = q~``.
    """
    q = states[:, 6:57]
    if lead == 0.0:
        return q.copy()
    from scipy.spatial.transform import Rotation

    w = states[:, 57 + 6 :].reshape(-1, 3)
    r = Rotation.from_rotvec(q.reshape(-1, 3)) * Rotation.from_rotvec(lead * w)
    return r.as_rotvec().reshape(q.shape)


def flat_ankle_targets(target: np.ndarray, corr: np.ndarray, states: np.ndarray, ref_state: np.ndarray,
                       planted: np.ndarray, keep: bool) -> np.ndarray:  # fmt: skip
    """(K, m, 51) PD targets whose ankle of each planted foot turns the foot to the reference foot's
    world orientation given the candidate's hip and knee targets and its start state's root:
    ``R_ankle = (R_root R_hip R_knee)^-1 R~_foot``, plus the ankle's correction when ``keep``."""
    from scipy.spatial.transform import Rotation as R

    out = target.copy()
    k, m, _ = target.shape
    root = R.from_rotvec(np.repeat(states[:, 3:6], m, axis=0))
    ref_root = R.from_rotvec(ref_state[3:6])
    for f, ankle in enumerate(ANKLES):
        if not planted[f]:
            continue
        knee = PARENTS[ankle]
        ih, ik, ia = (3 * MOVABLE_SMPL.index(j) for j in (PARENTS[knee], knee, ankle))
        ref_q = [R.from_rotvec(ref_state[6 + i : 9 + i]) for i in (ih, ik, ia)]
        foot = ref_root * ref_q[0] * ref_q[1] * ref_q[2]
        chain = root * R.from_rotvec(target[..., ih : ih + 3].reshape(-1, 3))
        chain = chain * R.from_rotvec(target[..., ik : ik + 3].reshape(-1, 3))
        flat = (chain.inv() * foot).as_rotvec().reshape(k, m, 3)
        out[..., ia : ia + 3] = flat + (corr[..., ia : ia + 3] if keep else 0.0)
    return out


def _merge(roll: Rollout, sub: Rollout, idx: np.ndarray) -> Rollout:
    """``roll`` with candidates ``idx`` replaced by ``sub``'s."""
    states = roll.states.copy()
    states[idx] = sub.states
    contacts = roll.contacts.copy()
    contacts[idx] = sub.contacts
    invalid = roll.invalid.copy()
    invalid[idx] = sub.invalid
    f = roll.features
    parts = {}
    for name in (fl.name for fl in fields(Features)):
        a = getattr(f, name)
        if a is None:
            parts[name] = None
            continue
        a = a.copy()
        a[idx] = getattr(sub.features, name)
        parts[name] = a
    return Rollout(states, Features(**parts), contacts, invalid)


def save_diagnostics(result: TrialResult, directory: str | os.PathLike[str]) -> None:
    """Per-frame diagnostics of a trial as ``diagnostics.npz`` and ``diagnostics.csv`` (atomic)."""
    d = Path(directory)
    with atomic_path(d / "diagnostics.npz") as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **result.diagnostics)
    keys = list(result.diagnostics)
    lines = [",".join(keys)]
    for i in range(len(result.diagnostics["frame"])):
        row = []
        for k in keys:
            v = result.diagnostics[k][i]
            row.append(str(int(v)) if v.dtype.kind in "biu" else f"{float(v):.6g}")
        lines.append(",".join(row))
    with atomic_path(d / "diagnostics.csv") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
