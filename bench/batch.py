"""Speed-up of a capture batch on 2 workers (local processes, Ray tasks) against the same batch serially.

Four short keypoint inputs (DeepMimic clips seen by a virtual camera, as ``mocon demo`` makes them) are
captured by :func:`mocon.pipeline.batch.capture_batch` three ways, each into a fresh folder: serially
in this process, on ``--workers`` local processes and as Ray tasks on a local Ray instance of
``--workers`` CPUs; ``--repeats`` rounds of the three, each round in the next rotation of their order
(a shared machine's speed drifts by tens of per cent over minutes: one round's serial run can be a
third slower than the next's), and each mode's speed-up is the median of its rounds' ratios to the
same round's serial run. Each job computes on 1 thread in all three (torch, MuJoCo, libigl's scene SDF, BLAS:
:mod:`mocon.distribute.job`), so serially it uses 1 core and 2 workers can use 2; the parallel timings
include starting the workers (imports), the Ray timing not Ray's own start. The results are checked
to be the same files in the three modes. The serial seconds of each input bound the speed-up any
scheduler can reach on an uneven batch (printed as ``speedup_bound``). Other processes on the machine
distort the timings: the 1-minute load average before and after is printed (``load_before`` is the
others' load; above ~0.3 the speed-ups are not to be trusted).

    python bench/batch.py [--frames 30] [-n 200] [-k 10] [--workers 2] [--repeats 3]
Last line: name=value pairs.
"""

from __future__ import annotations

import argparse
import itertools
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from mocon.body import load_body_model
from mocon.distribute import Where
from mocon.formats.deepmimic import load_deepmimic
from mocon.formats.keypoints import write_kp_json
from mocon.kinematic.synthetic import observe, place_on_ground
from mocon.motion import Motion
from mocon.pipeline.batch import capture_batch
from mocon.pipeline.capture import CaptureOptions

# Chosen when kick's capture took ~1.9x the others' (its fit sampled the ground slab's SDF with libigl
# 3 times, 8 s each on 1 thread; walk, run, kick, jump allowed 1.76x on 2 workers at best): the fit now
# takes the ground's exact plane (SceneSDF.from_scene), and these four are within 15% of each other.
CLIPS = ("walk", "run", "punch", "jump")


def _inputs(folder: Path, frames: int, clips: tuple[str, ...] = CLIPS) -> list[Path]:
    body = load_body_model("free")
    paths = []
    for clip in clips:
        truth = place_on_ground(load_deepmimic(clip, fps=30.0).slice(0, frames), body)
        paths.append(folder / f"{clip}.json")
        write_kp_json(paths[-1], observe(truth, body, seed=0).track())
    return paths


def _timed(inputs: list[Path], out: Path, opts: CaptureOptions, where: Where) -> tuple[float, list[float]]:
    """Wall seconds of the batch and each input's own seconds (its summary row)."""
    t0 = time.perf_counter()
    res = capture_batch(inputs, out, opts, where)
    seconds = time.perf_counter() - t0
    if res.failed:
        raise SystemExit(f"{out}: {[(r['name'], r['error']) for r in res.failed]}")
    return seconds, [float(r["seconds"]) for r in res.rows]


def in_order_makespan(jobs: list[float], workers: int) -> float:
    """The wall time of ``jobs`` (seconds) on ``workers`` without overhead when each worker that comes
    free takes the next job in their order, as :mod:`mocon.distribute`'s pool and Ray runner do."""
    free = [0.0] * workers
    for j in jobs:
        k = free.index(min(free))
        free[k] += j
    return max(free)


def best_makespan(jobs: list[float], workers: int) -> float:
    """The shortest wall time of ``jobs`` (seconds) on ``workers`` without overhead (exhaustive over
    assignments: the bound an uneven batch puts on any scheduler's speed-up)."""
    return min(
        max(sum(j for j, w in zip(jobs, assign, strict=True) if w == k) for k in range(workers))
        for assign in itertools.product(range(workers), repeat=len(jobs))
    )


MODES = ("serial", "local", "ray")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("-n", type=int, default=200)
    ap.add_argument("-k", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--repeats",
        type=int,
        default=1,
        help="rounds of the three modes, each round in the next rotation of their order",
    )
    ap.add_argument("--clips", default=",".join(CLIPS), help="DeepMimic clips, one input each, in this order")
    a = ap.parse_args()
    import ray

    opts = CaptureOptions(sampler="uniform", num_samples=a.n, num_saved=a.k, threads=1, render=False,
                          progress=False)  # fmt: skip
    wheres = {"serial": Where(), "local": Where(workers=a.workers), "ray": Where(ray="auto")}
    load_before = os.getloadavg()[0]
    walls: dict[str, list[float]] = {m: [] for m in MODES}
    per_input: dict[str, list[list[float]]] = {m: [] for m in MODES}
    with tempfile.TemporaryDirectory(prefix="mocon-bench-batch-") as tmp:
        root = Path(tmp)
        inputs = _inputs(root, a.frames, tuple(a.clips.split(",")))
        for r in range(a.repeats):
            for mode in MODES[r % 3 :] + MODES[: r % 3]:
                if mode == "ray":
                    ray.init(num_cpus=a.workers, include_dashboard=False, log_to_driver=False)
                wall, secs = _timed(inputs, root / f"{mode}{r}", opts, wheres[mode])
                if mode == "ray":
                    ray.shutdown()
                walls[mode].append(wall)
                per_input[mode].append(secs)
                print(f"round {r + 1}/{a.repeats} {mode}: {wall:.1f} s", flush=True)
        for p in inputs:
            want = Motion.load(root / "serial0" / p.stem / "physical.npz").poses
            for mode, r in itertools.product(MODES, range(a.repeats)):
                got = Motion.load(root / f"{mode}{r}" / p.stem / "physical.npz").poses
                if not np.array_equal(got, want):
                    raise SystemExit(f"{mode}{r}/{p.stem}: not the serial result")
    # each round's speed-up against that round's serial run; the median over rounds
    speed = {m: [s / w for s, w in zip(walls["serial"], walls[m], strict=True)] for m in ("local", "ray")}
    local, on_ray = (float(np.median(speed[m])) for m in ("local", "ray"))
    serial = float(np.median(walls["serial"]))
    rounds = ", ".join(f"{m} " + " ".join(f"{x:.2f}" for x in speed[m]) for m in speed)
    print(f"{len(inputs)} inputs x {a.frames} frames, N={a.n} K={a.k}, {a.repeats} round(s): serial "
          f"{serial:.1f} s (median), {a.workers} local workers {local:.2f}x, Ray on {a.workers} CPUs "
          f"{on_ray:.2f}x (medians of each round's ratio; rounds: {rounds}); same results")  # fmt: skip
    # each input's median seconds over the rounds, per mode
    median = {m: [float(np.median(c)) for c in zip(*per_input[m], strict=True)] for m in MODES}
    jobs = median["serial"]
    bound = sum(jobs) / best_makespan(jobs, a.workers)
    in_order = sum(jobs) / in_order_makespan(jobs, a.workers)
    for mode, secs in median.items():
        per = ", ".join(f"{p.stem} {j:.1f}" for p, j in zip(inputs, secs, strict=True))
        print(f"{mode} seconds per input (median): {per} (sum {sum(secs):.1f})")
    print(
        f"the serial seconds' best split on {a.workers} workers allows {bound:.2f}x, taken in their "
        f"order {in_order:.2f}x"
    )
    load_after = os.getloadavg()[0]
    print(f"1-minute load average: {load_before:.2f} before (others), {load_after:.2f} after")
    print(
        f"inputs={len(inputs)} frames={a.frames} workers={a.workers} repeats={a.repeats} "
        f"serial_s={serial:.2f} speedup_local={local:.2f} speedup_ray={on_ray:.2f} "
        f"speedup_local_min={min(speed['local']):.2f} speedup_ray_min={min(speed['ray']):.2f} "
        f"speedup_bound={bound:.2f} speedup_in_order={in_order:.2f} "
        f"load_before={load_before:.2f} load_after={load_after:.2f}"
    )


if __name__ == "__main__":
    main()
