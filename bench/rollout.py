"""Benchmark: candidates per second of one sampling frame (1000 candidates x 8 substeps at 240 Hz).

Measures, in one run on the same model (FreeBody mean shape, flat floor, standing start with a push):
the single-thread ``mj_step`` rate, then ``Simulator.frame`` (mujoco.rollout + the FrameBatch
post-processing) on 1 and 2 threads. The limit on T threads is T x raw / 8 candidates per second;
``limit_ratio_2t`` = achieved / limit. Last line is machine-readable.

    python bench/rollout.py [--candidates 1000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from mocon.body import load_body_model
from mocon.character import build_character
from mocon.sim import Simulator


def _start_state(sim: Simulator) -> np.ndarray:
    s = sim.standing_state()
    s[57 + 6 :] += np.random.default_rng(0).normal(scale=0.3, size=51)
    return s


def raw_rate(sim: Simulator, start: np.ndarray, targets: np.ndarray, repeats: int) -> float:
    """Serial mj_step per second over the same candidate frames (re-set to the start each frame)."""
    m = sim.model
    d = mujoco.MjData(m)
    full = sim.full_state(start)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
    best = 0.0
    n = len(targets)
    for _ in range(repeats):
        t0 = time.perf_counter()
        for i in range(n):
            mujoco.mj_setState(m, d, full, spec)
            d.qacc_warmstart[:] = 0.0
            d.ctrl[:] = targets[i]
            for _ in range(sim.substeps):
                mujoco.mj_step(m, d)
        best = max(best, n * sim.substeps / (time.perf_counter() - t0))
    return best


def frame_time(sim: Simulator, start: np.ndarray, targets: np.ndarray, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fb = sim.frame(start, targets[None])
        best = min(best, time.perf_counter() - t0)
    assert fb.valid.mean() > 0.9
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--candidates", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=4)
    args = ap.parse_args()
    ch = build_character(load_body_model("free"))
    rng = np.random.default_rng(1)
    targets = rng.normal(scale=0.15, size=(args.candidates, 51))
    with Simulator(ch, nthread=0) as s1, Simulator(ch, nthread=2) as s2:
        start = _start_state(s1)
        s1.frame(start, targets[None])  # warm up (buffers, threads)
        s2.frame(start, targets[None])
        # The machine may be shared: interleave the three measurements and keep the best of each.
        raw, t1, t2 = 0.0, np.inf, np.inf
        for _ in range(args.repeats):
            raw = max(raw, raw_rate(s1, start, targets, 1))
            t1 = min(t1, frame_time(s1, start, targets, 1))
            t2 = min(t2, frame_time(s2, start, targets, 1))
    c1, c2 = args.candidates / t1, args.candidates / t2
    limit1, limit2 = raw / s1.substeps, 2 * raw / s1.substeps
    print(f"model: nq={s1.model.nq} nv={s1.model.nv} nu={s1.model.nu}, {s1.substeps} substeps at 240 Hz")
    print(f"serial mj_step: {raw:.0f} steps/s -> limit {limit1:.0f} cand/s (1 thread), {limit2:.0f} (2)")
    print(f"1 thread : {t1:.3f} s/frame, {c1:.0f} cand/s, ratio {c1 / limit1:.2f}")
    print(f"2 threads: {t2:.3f} s/frame, {c2:.0f} cand/s, ratio {c2 / limit2:.2f}")
    print(
        f"raw_steps_per_s={raw:.0f} cand_per_s_1t={c1:.0f} cand_per_s_2t={c2:.0f} "
        f"limit_ratio_2t={c2 / limit2:.3f} frame_s_2t={t2:.4f}"
    )


if __name__ == "__main__":
    main()
