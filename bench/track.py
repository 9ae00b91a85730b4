"""Seconds per tracked frame at the paper's N=1000, K=20 against the pure rollout of as many candidates.

Baseline (measured in the same run): one ``Simulator.frame`` call simulating the same number of
candidates (1000 x 8 substeps) from K start states, i.e. the simulation alone. The ratio is the
tracker's overhead (sampling, losses, selection; the selection's lookahead rolls 60 candidates on 6
frames: ``uniform_greedy`` is the same sampler without it). The CMA-ES sampler simulates K * popsize *
generations = 3600 candidates per frame (in 30 batched rounds) and is reported separately.

    python bench/track.py [--frames 6] [--threads 2] [--cmaes]
Last line: name=value pairs.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mocon.body import load_body_model
from mocon.control.dynamics import SimDynamics
from mocon.control.samplers import make_sampler
from mocon.control.tracker import Tracker, TrackSettings
from mocon.formats.deepmimic import load_deepmimic


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--k", type=int, default=20)
    ap.add_argument("--cmaes", action="store_true", help="also time the CMA-ES sampler")
    a = ap.parse_args()
    dyn = SimDynamics.create(load_body_model("free"), nthread=a.threads)
    ref = load_deepmimic("walk", fps=30, rest=dyn.character.rest_joints).slice(0, a.frames + 1)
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
    # label: (sampler, setting overrides); uniform_greedy selects without the lookahead (the paper's)
    runs = {"uniform": ("uniform", {}), "uniform_greedy": ("uniform", {"lookahead_frames": 0})}
    runs |= {name: (name, {}) for name in ["gaussian"] + (["cmaes"] if a.cmaes else [])}
    for name, (sampler, overrides) in runs.items():
        st = TrackSettings.from_config(num_samples=a.n, num_saved=a.k, max_restarts=0, **overrides)
        tr = Tracker(dyn, make_sampler(sampler), st)
        dyn.rollouts = 0
        t0 = time.perf_counter()
        r = tr.track(ref, seed=0)
        frames = max(1, r.best.frames_done - 1)
        results[name] = ((time.perf_counter() - t0) / frames, dyn.rollouts / frames)
        print(
            f"{name}: {results[name][0]:.3f} s/frame, {results[name][1]:.0f} rollouts/frame, frames={frames}"
        )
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
