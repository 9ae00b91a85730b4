"""Seconds per tracked frame at the paper's N=1000, K=20 against the pure rollout of as many candidates.

Baseline (measured in the same run): one ``Simulator.frame`` call simulating the same number of
candidates (1000 x 8 substeps) from K start states, i.e. the simulation alone. The ratio is the
tracker's overhead (sampling, losses, selection; the selection's lookahead rolls 3K = 60 candidates on 6
frames: ``uniform_greedy`` is the same sampler without it). The CMA-ES sampler simulates K * popsize *
generations = 3600 candidates per frame (in 30 batched rounds) and is reported separately. The neural
prior (the shipped weights, at their learnt sigma) is timed at N and at ``--prior-n`` (200, the fifth of
the paper's budget that Neural MoCon claims), both against the rollout of N candidates.

    python bench/track.py [--frames 6] [--threads 2] [--cmaes] [--prior-n 200]
Last line: name=value pairs.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mocon.body import load_body_model
from mocon.control.dynamics import SimDynamics
from mocon.control.tracker import Tracker, TrackSettings
from mocon.formats.deepmimic import load_deepmimic
from mocon.motion import Motion
from mocon.prior.sampler import sampler_named


def _time_frames(tr: Tracker, dyn: SimDynamics, ref: Motion, frames: int) -> tuple[float, float]:
    """(seconds, rollouts) per frame of the tracker's first ``frames`` searched frames of ``ref``."""
    done: dict[str, float] = {}
    t0 = time.perf_counter()

    def timed(t: int, _total: int) -> None:
        if t == frames + 1 and "s" not in done:  # frames 1..frames searched
            done["s"], done["rollouts"] = time.perf_counter() - t0, dyn.rollouts

    dyn.rollouts = 0
    r = tr.track(ref, seed=0, progress=timed)
    if "s" not in done:
        raise SystemExit(f"{tr.sampler.name}: the track failed at frame {r.best.frames_done}, nothing timed")
    return done["s"] / frames, done["rollouts"] / frames


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--k", type=int, default=20)
    ap.add_argument("--cmaes", action="store_true", help="also time the CMA-ES sampler")
    ap.add_argument("--prior-n", type=int, default=200, help="N of the prior's second row")
    a = ap.parse_args()
    dyn = SimDynamics.create(load_body_model("free"), nthread=a.threads)
    # the clip runs 6 frames past the timed ones, so that the lookahead of the last timed frame is whole
    clip = load_deepmimic("walk", fps=30, rest=dyn.character.rest_joints)
    ref = clip.slice(0, min(clip.num_frames, a.frames + 1 + TrackSettings.from_config().lookahead_frames))
    states = dyn.reference_states(ref)

    # baseline: pure batched rollout of N candidates from K states, same frames
    k, per = a.k, a.n // a.k
    rng = np.random.default_rng(0)
    dyn.rollout(states[:k].repeat(1, 0)[:1].repeat(k, 0), np.zeros((k, per, 51)))  # warm up
    t0 = time.perf_counter()
    for t in range(1, a.frames + 1):
        start = np.repeat(states[t - 1 : t], k, axis=0)
        dyn.rollout(start, states[t, 6:57][None, None] + rng.normal(scale=0.1, size=(k, per, 51)))
    rollout_s = (time.perf_counter() - t0) / a.frames

    results = {}
    # label: (sampler, N, setting overrides); uniform_greedy selects without the lookahead (the paper's)
    runs = {"uniform": ("uniform", a.n, {}), "uniform_greedy": ("uniform", a.n, {"lookahead_frames": 0})}
    runs |= {name: (name, a.n, {}) for name in ["gaussian"] + (["cmaes"] if a.cmaes else [])}
    runs |= {"prior": ("prior", a.n, {}), f"prior_n{a.prior_n}": ("prior", a.prior_n, {})}
    for name, (sampler, n, overrides) in runs.items():
        # one search is timed (a successful trial's refinement pass, control.yaml refine, is another)
        st = TrackSettings.from_config(num_samples=n, num_saved=a.k, max_restarts=0, refine_passes=0,
                                       **overrides)
        tr = Tracker(dyn, sampler_named(sampler), st)
        spf, rpf = results[name] = _time_frames(tr, dyn, ref, a.frames)
        print(f"{name}: {spf:.3f} s/frame, {rpf:.0f} rollouts/frame, N={n}, frames={a.frames}")
    dyn.close()
    print(f"rollout baseline: {rollout_s:.3f} s/frame ({a.n} candidates, {a.threads} threads)")
    pairs = [f"rollout_s_per_frame={rollout_s:.4f}"]
    for name, (spf, rpf) in results.items():
        pairs += [
            f"{name}_s_per_frame={spf:.4f}",
            f"{name}_vs_rollout={spf / rollout_s:.2f}",
            f"{name}_rollouts={rpf:.0f}",
        ]
    print(" ".join(pairs))


if __name__ == "__main__":
    main()
