"""Benchmark: candidates per second of one sampling frame, MuJoCo vs PyBullet, measured in one run.

Same model (FreeBody mean shape, flat floor, standing start with a push), same targets (uniform within
0.3 rad of the rest pose), one frame = 8 control steps at 240 Hz. MuJoCo: ``Simulator.frame`` on
``--workers`` rollout threads; PyBullet: ``PyBulletSimulator.frame`` on ``--workers`` processes (and
in-process, ``workers=0``). Best of ``--repeats``. Last line is machine-readable ``name=value`` pairs.

    python bench/rollout_pybullet.py [--candidates 1000] [--workers 2] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mocon.body import load_body_model
from mocon.character import build_character
from mocon.sim.backend import make_simulator


def rate(sim, start: np.ndarray, targets: np.ndarray, repeats: int) -> float:
    sim.frame(start, targets[:4])  # warm up (pool start, buffers)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fb = sim.frame(start, targets)
        best = min(best, time.perf_counter() - t0)
        assert fb.valid.mean() > 0.9
    return len(targets) / best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--candidates", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    ch = build_character(load_body_model("free"))
    rng = np.random.default_rng(0)
    targets = rng.uniform(-0.3, 0.3, size=(args.candidates, 51))
    out = {}
    with make_simulator("mujoco", ch, workers=args.workers) as mj:
        start = mj.standing_state()
        start[57 + 6 :] += rng.normal(scale=0.3, size=51)
        out["mujoco"] = rate(mj, start, targets, args.repeats)
    with make_simulator("pybullet", ch, workers=args.workers) as pb:
        out["pybullet"] = rate(pb, start, targets, args.repeats)
    n0 = max(50, args.candidates // 10)  # in-process PyBullet, fewer candidates (slow)
    with make_simulator("pybullet", ch, workers=0) as pb0:
        out["pybullet_1proc"] = rate(pb0, start, targets[:n0], args.repeats)
    for k, v in out.items():
        print(f"{k:16s} {v:9.0f} candidates/s  ({1000 / v:.2f} s per 1000-candidate frame)")
    ratio = out["mujoco"] / out["pybullet"]
    print(f"mujoco / pybullet on {args.workers} workers: {ratio:.1f}x")
    print(
        f"candidates={args.candidates} workers={args.workers} mujoco_cps={out['mujoco']:.0f} "
        f"pybullet_cps={out['pybullet']:.0f} pybullet_1proc_cps={out['pybullet_1proc']:.0f} "
        f"ratio_mujoco_over_pybullet={ratio:.2f}"
    )


if __name__ == "__main__":
    main()
