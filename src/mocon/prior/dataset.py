"""Training pairs of the distribution prior and their CMA-ES pseudo ground truth (supplement, "Training
details" and "CMA-ES").

A pair is (character state ``s_{t-1}``, reference pose ``q~_t``) taken from a mocap clip resampled to
the sampling rate (30 Hz): retargeted with the foot-preserving leg IK onto the character's body
(``load_deepmimic(clip, body=...)``) as the tracker's references are, and shifted once per clip so its
lowest foot point touches the ground (``ground_reference: clip``, recorded as ``true`` in ``meta.json``
whenever the tracker grounds at all; the tracker's per-frame ``stance`` grounding is not applied to the
pairs: it would further lower the frames whose planted foot hovers). The state of frame ``t-1`` comes
from the clip by interpolation (slerp of the rows, :meth:`mocon.motion.Motion.resample`; velocities by
central finite differences, as the tracker's reference, :class:`mocon.control.dynamics.SimDynamics`)
plus Gaussian noise (``prior.yaml`` ``dataset.noise``) "to simulate the discrepancy of real simulation";
the reference is the clip's frame ``t``. For each pair a ``(mu_w, lambda)``-CMA-ES
(:class:`mocon.control.samplers.CMAESSampler`, popsize 6, 30 generations) searches the 51-D correction
``dq`` minimising ``L_sam`` (:mod:`mocon.control.losses`, weights of ``control.yaml``) of the state
simulated for one frame from ``s_{t-1}`` under the target ``base_t (+) dq`` against the reference state
at ``t``, where ``base_t = R(q~_t) exp(lead w~_t)`` is the tracker's base target
(:func:`mocon.control.tracker.lead_targets`, ``control.yaml`` ``target_lead``; the lead used is stored
in ``meta.json`` and in the trained weights, so a tracker with another lead can shift the corrections).
Its final mean and per-coordinate std are the pseudo ground-truth distribution ``D(mu, sigma)`` of Eq. 5
(std floored at ``dataset.min_std``; coordinates with a zero-width bound get mean 0 and that floor).
CMA-ES starts with per-coordinate std ``sigma0`` times the bound width (``dataset.cmaes.spread:
bounds``) or times the tracker's sampling widths (``widths``, ``control.yaml`` ``samplers.widths``;
coordinates of width 0 are not searched).

**States the tracker visits** (``dataset.states: tracked``; ``interpolated`` is the supplement's
recipe above). Each clip is tracked once (``dataset.tracking``: the default sampler with N, K, the
seed and at most ``max_frames`` frames, 0: all) as ``mocon track`` would, and a pair is (the traced
path's state at ``t-1`` plus the same noise, the tracker's own reference state at ``t``: grounded per
stance and with supported feet) with the tracker's base target ``base_t``; ``t`` runs over the frames
the track reached (a track that falls gives its frames before the fall). The tracks are cached as
``DIR/tracks/<clip>.npz`` (``states``, ``ref_states``, ``base``), so a rerun does not track again.

Output: ``DIR/meta.json`` (clips, pairs, seed, settings) and ``DIR/shard_XXXXX.npz``, each holding
``shard_size`` pairs: ``state`` (P, 114) noisy start states, ``ref_state`` (P, 114), ``base`` (P, 51)
base targets, ``ref_joints``
(P, 24, 3) world joints of the reference, ``mu``/``std``/``best`` (P, 51), ``zero_loss`` (L_sam of
``dq = 0``), ``best_loss``, ``mean_loss`` (L_sam at the final mean), ``clip``, ``frame``. Shards are
written atomically and a rerun skips the ones that exist, so an interrupted run resumes. Each shard is one
job of :mod:`mocon.distribute` (this process, local worker processes or Ray tasks; one simulator per
worker); the pairs and each shard's noise and CMA-ES seeds depend only on the seed and the shard index,
so the result does not depend on where the shards ran. A shard that fails does not stop the others.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from mocon import config
from mocon.body.skeleton import NUM_ACTUATED_DOF
from mocon.control.losses import Features, loss_sam, loss_terms, weights_from
from mocon.control.samplers import CMAESSampler, ReferenceFrame, correction_bounds, sampling_widths
from mocon.distribute import DONE, Job, Where, run_jobs
from mocon.errors import MoconError
from mocon.fileio import atomic_path
from mocon.formats.reference import is_motion_file, load_reference, reference_name
from mocon.sim.state import Q_DIM, STATE_DIM

PSEUDO_GT = ("cmaes", "beam")
# per-pair shapes of what beam_pairs gathers from a track
BEAM_SHAPES: dict[str, tuple[int, ...]] = {
    "state": (STATE_DIM,), "ref_state": (STATE_DIM,), "base": (NUM_ACTUATED_DOF,), "mu": (NUM_ACTUATED_DOF,),
    "std": (NUM_ACTUATED_DOF,), "best": (NUM_ACTUATED_DOF,), "best_loss": (), "frame": (),
}  # fmt: skip
SHARD_KEYS = (
    "state", "ref_state", "base", "ref_joints", "mu", "std", "best", "zero_loss", "best_loss", "mean_loss",
    "clip", "frame",
)  # fmt: skip


def prior_config() -> dict[str, Any]:
    return config.load("prior")


# ------------------------------------------------------------------------------------ simulation
def make_dynamics(nthread: int = 1):
    """The tracker's MuJoCo dynamics for the default character (FreeBody, zero shape)."""
    from mocon.body import load_body_model
    from mocon.control.dynamics import SimDynamics

    return SimDynamics.create(load_body_model("free"), nthread=nthread)


def score_corrections(
    dyn: Any,
    states: np.ndarray,
    ref_states: np.ndarray,
    base: np.ndarray,
    corrections: np.ndarray,
    ref_features: Features | None = None,
    weights: dict[str, float] | None = None,
) -> tuple[np.ndarray, Any]:
    """L_sam (P, m) of corrections (P, m, 51) from start states (P, 114) against references (P, 114).

    Each pair has its own reference (target ``base + dq``, ``base`` (P, 51), and the loss); inf where the
    rollout blew up. Returns the losses and the rollout (P*m results, pair-major).
    """
    p, m, _ = corrections.shape
    if weights is None:
        weights = weights_from(config.load("control")["weights"])
    if ref_features is None:
        ref_features = dyn.features(ref_states)
    targets = base[:, None] + corrections
    roll = dyn.rollout(states, targets)
    out = np.empty((p, m))
    for i in range(p):
        sl = slice(i * m, (i + 1) * m)
        out[i] = loss_sam(loss_terms(roll.features[sl], ref_features[i : i + 1]), weights)
    out[roll.invalid.reshape(p, m) | ~np.isfinite(out)] = np.inf
    return out, roll


def initial_stds(cmaes: dict[str, Any]) -> np.ndarray | None:
    """The per-coordinate scale CMA-ES's ``sigma0`` multiplies (``dataset.cmaes.spread``): None for the
    bound widths (``bounds``, the sampler's default) or the sampling widths (``widths``)."""
    spread = str(cmaes.get("spread", "bounds"))
    if spread not in ("bounds", "widths"):
        raise MoconError(f"prior config: dataset.cmaes.spread must be 'bounds' or 'widths', got {spread!r}")
    return sampling_widths() if spread == "widths" else None


def cmaes_pseudo_gt(
    dyn: Any,
    states: np.ndarray,
    ref_states: np.ndarray,
    base: np.ndarray,
    rng: np.random.Generator,
    settings: dict[str, Any] | None = None,
    index: int = 0,
) -> dict[str, np.ndarray]:
    """Batched CMA-ES, one instance per pair: the pseudo ground-truth (mu, std) and diagnostics."""
    cfg = dict(prior_config()["dataset"]["cmaes"]) if settings is None else dict(settings)
    min_std = float((settings or {}).get("min_std", prior_config()["dataset"]["min_std"]))
    p = states.shape[0]
    ref_feat = dyn.features(ref_states)
    sampler = CMAESSampler(
        popsize=int(cfg["popsize"]),
        generations=int(cfg["generations"]),
        sigma0=float(cfg["sigma0"]),
        warm_start=False,
        stds=initial_stds(cfg),
    )
    frame = ReferenceFrame(index=index, pose=np.zeros(NUM_ACTUATED_DOF), state=np.zeros(114))
    zero_loss, _ = score_corrections(
        dyn, states, ref_states, base, np.zeros((p, 1, NUM_ACTUATED_DOF)), ref_feat
    )
    best_loss = zero_loss[:, 0].copy()
    best = np.zeros((p, NUM_ACTUATED_DOF))
    for _ in range(sampler.rounds):
        corr = sampler.propose(states, frame, sampler.popsize, rng)
        loss, _ = score_corrections(dyn, states, ref_states, base, corr, ref_feat)
        for _ in range(int(cfg.get("max_resampling", 0))):
            bad = ~np.isfinite(loss)
            if not bad.any():
                break
            ki, mi = np.nonzero(bad)
            fresh = sampler.redraw(ki, rng)
            corr = corr.copy()
            corr[ki, mi] = fresh
            sub, _ = score_corrections(
                dyn, states[ki], ref_states[ki], base[ki], fresh[:, None], ref_feat[ki]
            )
            loss[ki, mi] = sub[:, 0]
        sampler.observe(corr, loss)
        i = np.argmin(loss, axis=1)
        better = loss[np.arange(p), i] < best_loss
        best[better] = corr[np.arange(p), i][better]
        best_loss[better] = loss[np.arange(p), i][better]
    free = sampler.free
    mu = np.zeros((p, NUM_ACTUATED_DOF))
    std = np.full((p, NUM_ACTUATED_DOF), min_std)
    for k, es in enumerate(sampler._es):
        mu[k, free] = es.result.xfavorite
        std[k, free] = np.maximum(np.asarray(es.result.stds), min_std)
    mean_loss, _ = score_corrections(dyn, states, ref_states, base, mu[:, None], ref_feat)
    return {"mu": mu, "std": std, "best": best, "zero_loss": zero_loss[:, 0], "best_loss": best_loss,
            "mean_loss": mean_loss[:, 0]}  # fmt: skip


# ------------------------------------------------------------------------------------ pairs
def clip_states(dyn: Any, clip: str, fps: float, ground: bool = True) -> np.ndarray:
    """(T, 114) reference states of a clip (a DeepMimic name or a motion file,
    :func:`mocon.formats.reference.load_reference`) on the dynamics' character at ``fps``: a DeepMimic
    clip retargeted foot-preserving onto its body and, with ``ground``, one shift that puts the clip's
    lowest foot point on the ground (the tracker's ``clip`` grounding)."""
    from mocon.control.grounding import ground_states

    states = dyn.reference_states(load_reference(clip, fps=fps, body=dyn.body))
    return ground_states(dyn, states, "clip" if ground else "none", fps=fps)[0]


def clip_id(clip: str) -> str:
    """How a clip is recorded in ``meta.json`` and loaded by the workers: a DeepMimic clip's name or a
    motion file's absolute path; an error when ``clip`` names neither."""
    if is_motion_file(clip):
        reference_name(clip)  # exists
        return str(Path(clip).resolve())
    return reference_name(clip)


def clip_lengths(clips: Sequence[str], fps: float) -> list[int]:
    """Frames of each clip at ``fps``."""
    from mocon.formats.deepmimic import read_clip

    out = []
    for c in clips:
        if is_motion_file(c):
            out.append(load_reference(c, fps=fps).num_frames)
        else:
            times = read_clip(c).times
            out.append(int(np.floor(times[-1] * fps + 1e-6)) + 1)
    return out


def clip_tracker(dyn: Any, clip: str, fps: float, tracking: dict[str, Any]) -> Any:
    """A :class:`mocon.control.tracker.Tracker` with the default sampler at ``tracking``'s N and K, set
    up on the clip (at most ``tracking.max_frames`` frames; 0: all) as ``mocon track`` would."""
    from mocon.control.samplers import default_sampler, make_sampler
    from mocon.control.tracker import Tracker, TrackSettings

    settings = TrackSettings.from_config(num_samples=int(tracking["num_samples"]),
                                         num_saved=int(tracking["num_saved"]))  # fmt: skip
    tracker = Tracker(dyn, make_sampler(default_sampler()), settings)
    ref = load_reference(clip, fps=fps, body=dyn.body)
    if int(tracking.get("max_frames", 0)) > 0:
        ref = ref.slice(0, min(ref.num_frames, int(tracking["max_frames"])))
    tracker.setup(ref, None)
    return tracker


def tracked_path(dyn: Any, clip: str, fps: float, tracking: dict[str, Any]) -> dict[str, np.ndarray]:
    """The states the tracker visits on a DeepMimic clip (module text): ``states`` (F, 114) its traced
    path, ``ref_states`` (F, 114) and ``base`` (F, 51) its reference states and base targets over the
    F frames it reached."""
    tracker = clip_tracker(dyn, clip, fps, tracking)
    result = tracker.run_trial(int(tracking["seed"]))
    f = result.frames_done
    return {
        "states": result.states[:f],
        "ref_states": tracker.ref_states[:f],
        "base": tracker.base_targets[:f],
    }


def write_tracks(dyn: Any, clips: Sequence[str], fps: float, tracking: dict[str, Any], directory: Path,
                 progress: bool = True) -> list[int]:  # fmt: skip
    """Track each clip once into ``directory/<clip>.npz`` (skipped where it exists); the frames each
    track reached."""
    directory.mkdir(parents=True, exist_ok=True)
    lengths = []
    for clip in tqdm(clips, desc="prior-data tracks", unit="clip", disable=not progress, leave=False):
        path = directory / f"{reference_name(clip)}.npz"
        if not path.is_file():
            arrays = tracked_path(dyn, clip, fps, tracking)
            with atomic_path(path) as tmp, open(tmp, "wb") as fh:
                np.savez(fh, **arrays)
        with np.load(path) as z:
            lengths.append(int(z["states"].shape[0]))
    return lengths


def select_pairs(
    clips: Sequence[str], n: int, seed: int, fps: float, lengths: Sequence[int] | None = None
) -> list[tuple[str, int]]:
    """``n`` pairs (clip, t) with 1 <= t < T, drawn uniformly over all frames of the clips (``lengths``:
    each clip's T, default its length at ``fps``)."""
    lengths = clip_lengths(clips, fps) if lengths is None else lengths
    pool = [(c, t) for c, length in zip(clips, lengths, strict=True) for t in range(1, length)]
    if not pool:
        raise MoconError("the clips have no pair of consecutive frames")
    rng = np.random.default_rng([seed, 0])
    idx = rng.choice(len(pool), size=n, replace=n > len(pool))
    return [pool[int(i)] for i in idx]


def add_noise(states: np.ndarray, noise: dict[str, float], rng: np.random.Generator) -> np.ndarray:
    """States with Gaussian noise on root position/rotation, joint rotations and all velocities."""
    s = states.copy()
    p = s.shape[0]
    s[:, 0:2] += rng.normal(size=(p, 2)) * noise["root_pos"]
    s[:, 2] += rng.normal(size=p) * noise["root_pos"] * 0.2
    s[:, 3:6] += rng.normal(size=(p, 3)) * noise["root_rot"]
    s[:, 6:Q_DIM] += rng.normal(size=(p, 51)) * noise["joint_rot"]
    s[:, Q_DIM : Q_DIM + 3] += rng.normal(size=(p, 3)) * noise["root_vel"]
    s[:, Q_DIM + 3 : Q_DIM + 6] += rng.normal(size=(p, 3)) * noise["root_ang_vel"]
    s[:, Q_DIM + 6 :] += rng.normal(size=(p, 51)) * noise["joint_vel"]
    return s


# ------------------------------------------------------------------------------------ shards
@dataclass
class ShardJob:
    index: int
    pairs: list[tuple[str, int]]
    seed: int
    settings: dict[str, Any]
    tracks: str | None = None  # the tracks' folder (dataset.states: tracked)


_WORKER: dict[str, Any] = {}


def _worker_dynamics() -> Any:
    if "dyn" not in _WORKER:
        _WORKER["dyn"] = make_dynamics(nthread=1)
        _WORKER["clips"] = {}
    return _WORKER["dyn"]


def run_shard(job: ShardJob, *, path: Path) -> dict[str, float]:
    """Compute and atomically write one shard to ``path``; returns summary numbers."""
    dyn = _worker_dynamics()
    cache = _WORKER["clips"]
    ds = job.settings
    fps = float(ds["fps"])
    from mocon.control.tracker import lead_targets

    for c, _ in job.pairs:
        key = (c, job.tracks)
        if key in cache:
            continue
        if job.tracks is None:
            states = clip_states(dyn, c, fps, bool(ds["ground_reference"]))
            cache[key] = {"states": states, "ref_states": states,
                          "base": lead_targets(states, float(ds["target_lead"]))}  # fmt: skip
        else:
            with np.load(Path(job.tracks) / f"{reference_name(c)}.npz") as z:
                cache[key] = {k: z[k] for k in ("states", "ref_states", "base")}
    rng = np.random.default_rng([job.seed, 1, job.index])
    ref = np.stack([cache[c, job.tracks]["ref_states"][t] for c, t in job.pairs])
    prev = np.stack([cache[c, job.tracks]["states"][t - 1] for c, t in job.pairs])
    states = add_noise(prev, ds["noise"], rng)
    base = np.stack([cache[c, job.tracks]["base"][t] for c, t in job.pairs])
    cma_cfg = {**ds["cmaes"], "min_std": ds["min_std"]}
    gt = cmaes_pseudo_gt(dyn, states, ref, base, rng, cma_cfg, index=job.index)
    arrays = {
        "state": states,
        "ref_state": ref,
        "base": base,
        "ref_joints": dyn.features(ref).joints,
        **gt,
        "clip": np.array([reference_name(c) for c, _ in job.pairs]),
        "frame": np.array([t for _, t in job.pairs]),
    }
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
    return {"zero": float(np.mean(np.minimum(gt["zero_loss"], 1e6))), "best": float(np.mean(gt["best_loss"]))}


@dataclass
class BeamJob:
    index: int
    clip: str
    seed: int
    settings: dict[str, Any]


def beam_pairs(tracker: Any, seed: int, min_std: float) -> tuple[dict[str, np.ndarray], bool, int]:
    """One trial of ``tracker`` (set up on a clip) and the beam pseudo ground truth of the frames it
    reached (module text): per kept state at ``t``, its parent's state at ``t-1``, the tracker's
    reference state and base target at ``t``, the kept correction (``best``) and its loss, and the
    frame's target ``mu``, ``std`` (the K kept corrections' mean and std, floored at ``min_std``; the
    coordinates the sampler never draws get mean 0 and the floor). Also success and frames reached."""
    from mocon.control.samplers import sampling_widths

    free = sampling_widths() > 0
    kept: dict[str, Any] = {}
    result = tracker.run_trial(seed, checkpoint=lambda st: kept.__setitem__("beams", st.beams))
    beams = kept.get("beams", [])
    parts: dict[str, list[np.ndarray]] = {k: [] for k in BEAM_SHAPES}
    for t in range(1, len(beams)):
        b, prev = beams[t], beams[t - 1]
        k = len(b.parents)
        mu = np.where(free, b.corrections.mean(axis=0), 0.0)
        std = np.where(free, np.maximum(b.corrections.std(axis=0), min_std), min_std)
        block = {"state": prev.states[b.parents], "ref_state": tracker.ref_states[t],
                 "base": tracker.base_targets[t], "mu": mu, "std": std, "best": b.corrections,
                 "best_loss": b.losses, "frame": t}  # fmt: skip
        for key, value in block.items():
            parts[key].append(np.broadcast_to(value, (k, *BEAM_SHAPES[key])))
    arrays = {k: np.concatenate(v) if v else np.zeros((0, *BEAM_SHAPES[k])) for k, v in parts.items()}
    arrays["frame"] = arrays["frame"].astype(np.int64)
    return arrays, result.success, result.frames_done


def run_beam_shard(job: BeamJob, *, path: Path) -> dict[str, float]:
    """Track one clip (``dataset.tracking``) and atomically write its beam pairs to ``path``."""
    dyn = _worker_dynamics()
    ds = job.settings
    tracker = clip_tracker(dyn, job.clip, float(ds["fps"]), ds["tracking"])
    arrays, success, frames = beam_pairs(tracker, job.seed, float(ds["min_std"]))
    n = len(arrays["frame"])
    arrays.update(
        ref_joints=dyn.features(arrays["ref_state"]).joints if n else np.zeros((0, 24, 3)),
        zero_loss=np.full(n, np.nan),  # not computed: the beam's pairs have no CMA-ES run
        mean_loss=np.full(n, np.nan),
        clip=np.array([reference_name(job.clip)] * n),
    )
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
    return {"pairs": float(n), "success": float(success), "frames": float(frames)}


def _shard_ok(path: Path) -> bool:
    try:
        with np.load(path, allow_pickle=False) as z:
            return all(k in z.files for k in SHARD_KEYS)
    except (OSError, ValueError, EOFError):
        return False


def write_dataset(
    clips: Sequence[str],
    out_dir: str | os.PathLike[str],
    pairs: int,
    seed: int = 0,
    where: Where | None = None,
    settings: dict[str, Any] | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Write (or resume) a prior dataset; returns ``{"done": shards computed, "skipped": ..., ...}``.
    The shards run ``where`` says (default: one after the other here)."""
    if pairs < 1:
        raise MoconError(f"--pairs must be >= 1, got {pairs}")
    names = [clip_id(c) for c in clips]  # validates the names
    ds = dict(prior_config()["dataset"]) if settings is None else dict(settings)
    control = config.load("control")  # the tracker's conventions, recorded with the data
    ds.setdefault("target_lead", float(control.get("target_lead", 0.0)))
    ds.setdefault("ground_reference", bool(control.get("ground_reference", False)))
    mode = str(ds.get("states", "interpolated"))
    if mode not in ("interpolated", "tracked"):
        raise MoconError(f"prior config: dataset.states must be 'interpolated' or 'tracked', got {mode!r}")
    pseudo = str(ds.get("pseudo_gt", "cmaes"))
    if pseudo not in PSEUDO_GT:
        raise MoconError(
            f"prior config: dataset.pseudo_gt must be one of {', '.join(PSEUDO_GT)}, got {pseudo!r}"
        )
    initial_stds(ds["cmaes"])  # a bad spread fails here, not in every shard
    out = Path(out_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    # the beam takes every pair of the tracks: --pairs does not apply
    count = int(pairs) if pseudo == "cmaes" else None
    meta = {"clips": names, "pairs": count, "seed": int(seed), "settings": ds}
    meta_path = out / "meta.json"
    if meta_path.is_file():
        old = json.loads(meta_path.read_text())
        if old != json.loads(json.dumps(meta)):
            raise MoconError(
                f"{out}: holds a dataset made with other clips/pairs/seed/settings; use another -o"
            )
    else:
        with atomic_path(meta_path) as tmp:
            tmp.write_text(json.dumps(meta, indent=1))
    if pseudo == "beam":
        return _write_beam_shards(names, out, int(seed), ds, where, progress)
    tracks, lengths = None, None
    if mode == "tracked":
        tracks = out / "tracks"
        dyn = make_dynamics(nthread=int(ds["tracking"].get("threads", 1)))
        try:
            lengths = write_tracks(dyn, names, float(ds["fps"]), ds["tracking"], tracks, progress)
        finally:
            dyn.close()
    chosen = select_pairs(names, pairs, seed, float(ds["fps"]), lengths)
    size = int(ds["shard_size"])
    jobs = []
    skipped = 0
    for i, start in enumerate(range(0, pairs, size)):
        path = out / f"shard_{i:05d}.npz"
        if path.is_file() and _shard_ok(path):
            skipped += 1
            continue
        shard = ShardJob(
            i, chosen[start : start + size], int(seed), ds, None if tracks is None else str(tracks)
        )
        jobs.append(Job(path.stem, run_shard, (shard,), {"path": path}, outputs=("path",)))
    stats = _run_shard_jobs(jobs, out, where, skipped, "shards", progress)
    return {
        "done": len(jobs),
        "skipped": skipped,
        "shards": skipped + len(jobs),
        "zero_loss": float(np.mean([s["zero"] for s in stats])) if stats else float("nan"),
        "best_loss": float(np.mean([s["best"] for s in stats])) if stats else float("nan"),
    }


def _run_shard_jobs(jobs: list[Job], out: Path, where: Where | None, skipped: int, what: str,
                    progress: bool) -> list[dict[str, float]]:  # fmt: skip
    """Run the jobs ``where`` says; their summaries, or an error naming the first that failed."""
    outcomes = run_jobs(jobs, where or Where(), out, skipped=skipped, desc=f"prior-data {what}",
                        progress=progress)  # fmt: skip
    failed = [o for o in outcomes if o.status != DONE]
    if failed:
        first = failed[0]
        raise MoconError(f"{out}: {len(failed)} of {len(jobs)} {what} failed ({first.name}: {first.error}); "
                         "rerun to resume")  # fmt: skip
    return [o.value for o in outcomes]


def _write_beam_shards(clips: Sequence[str], out: Path, seed: int, ds: dict[str, Any], where: Where | None,
                       progress: bool) -> dict[str, Any]:  # fmt: skip
    """The beam pseudo ground truth: one shard (job) per clip, ``shard_XXXXX.npz`` in clip order."""
    jobs, skipped = [], 0
    for i, clip in enumerate(clips):
        path = out / f"shard_{i:05d}.npz"
        if path.is_file() and _shard_ok(path):
            skipped += 1
            continue
        jobs.append(Job(path.stem, run_beam_shard, (BeamJob(i, clip, seed, ds),), {"path": path},
                        outputs=("path",)))  # fmt: skip
    stats = _run_shard_jobs(jobs, out, where, skipped, "clips", progress)
    return {
        "done": len(jobs),
        "skipped": skipped,
        "shards": skipped + len(jobs),
        "pairs": int(sum(s["pairs"] for s in stats)),
        "tracked": int(sum(s["success"] for s in stats)),
    }


def load_dataset(data_dir: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """All shards of a dataset directory, concatenated in shard order."""
    d = Path(data_dir)
    files = sorted(d.glob("shard_*.npz"))
    if not files:
        raise MoconError(f"{d}: no shard_*.npz files (write them with `mocon prior-data`)")
    parts: dict[str, list[np.ndarray]] = {k: [] for k in SHARD_KEYS}
    for f in files:
        try:
            with np.load(f, allow_pickle=False) as z:
                for k in SHARD_KEYS:
                    parts[k].append(z[k])
        except (OSError, ValueError, EOFError, KeyError) as exc:
            raise MoconError(f"{f}: not a prior data shard ({exc})") from None
    return {k: np.concatenate(v) for k, v in parts.items()}


__all__ = [
    "add_noise",
    "cmaes_pseudo_gt",
    "correction_bounds",
    "load_dataset",
    "score_corrections",
    "select_pairs",
    "write_dataset",
]
