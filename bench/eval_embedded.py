"""The embedded benchmark at full size: every method of the paper's ablation on the whole DeepMimic
clips (jump, kick, walk, run, two camera azimuths each), N=1000, K=20, the fit's full iterations.

    python bench/eval_embedded.py [-o out/bench_eval] [--methods all] [--trials 1] [--size full]

Resumable: a rerun with the same folder skips the (case, method) results already there. Prints the
Markdown table and ends with a line of name=value headline figures (mm, share, seconds per frame).
Measured (2 cores, 2026-12): ~3 min per case and method (most tracks fail and use their 10 restarts),
so ~1.7 h for kinematic, full, uniform and gt-reference on the 9 cases; CMA-ES (~3600 candidates per
frame) takes several times longer per case.
"""

from __future__ import annotations

import argparse
import sys

from mocon.eval.harness import METHODS, EvalOptions, eval_dataset


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("-o", "--out", default="out/bench_eval")
    ap.add_argument("--methods", default="all")
    ap.add_argument("--trials", type=int, default=None)
    ap.add_argument("--size", default="full")
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    opts = EvalOptions(size=a.size, trials=a.trials, threads=a.threads)
    rep = eval_dataset("embedded", a.methods, a.out, opts=opts, log=lambda s: print(s, file=sys.stderr))
    print(rep.markdown)
    table = rep.tables.get("all") or next(iter(rep.tables.values()))
    pairs = []
    for mid, m in METHODS.items():
        row = table.get(m.row)
        if not row or "mpjpe" not in row:
            continue
        key = mid.replace("-", "_")
        for col in ("mpjpe", "pa_mpjpe", "e_s", "e_fz", "foot_skating", "success", "scored", "s_per_frame"):
            if row.get(col) is not None:
                pairs.append(f"{key}_{col}={row[col]:.4g}")
    print(" ".join(pairs))


if __name__ == "__main__":
    main()
