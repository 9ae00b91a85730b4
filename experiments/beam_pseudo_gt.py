"""A survival-aware pseudo ground truth for the prior: the tracker's own beam (issue 14; not in the tests).

    python experiments/beam_pseudo_gt.py OUT clip [clip ...] [-n 1000 -k 20] [--seed 0] [--threads 2]
    mocon prior-train OUT -o WEIGHTS --stage kl --epochs 60
    python bench/prior_efficiency.py --samplers kl --kl-weights WEIGHTS/prior_kl.pt --sigma-scale 1 ...

Each DeepMimic clip is tracked once with the uniform sampler (N, K); for every frame t the K states the
lookahead kept are pairs (their parent's state at t-1, the tracker's reference and base target at t)
and the target distribution of all K pairs of the frame is the kept corrections' per-coordinate mean
and std (floored at ``prior.yaml``'s ``min_std``): corrections that survived the 6-frame lookahead,
where the CMA-ES pseudo ground truth (``mocon prior-data``) is the best of one frame. OUT is a
``mocon prior-data``-format directory (one shard per clip; the CMA-ES loss columns are zeros and
``meta.json`` records the tracker's ``target_lead`` so ``mocon prior-train`` reads it).

Measured (2026-12-17; uniform N=1000, K=20, seed 0; walk run punch dance_a dance_b spin spinkick,
4480 pairs, 6 min; KL stage 60 epochs, 40 s): the kept corrections' std is 0.54 w (w the sampling
half widths; uniform's own is 0.577 w) and their mean is at the noise level of 20 draws (median |mu|
0.10 w): the selection barely prefers a correction per coordinate. Tracked at the learnt sigma (scale
1), N=200, K=20, 2 trials (success, frames, MPJPE / e_S mm): walk 2/2 23.7 / 7.27, run 2/2 47.3 / 13.80,
kick 0/2 37 of 47, jump 0/2 30 of 54; the same N with uniform: walk 30.2 / 9.75, run 2/2 49.9 / 15.55,
kick 1/2 (38), jump 0/2 (38); a Gaussian about zero at 0.54 w: walk 25.6 / 8.15, run 1/2 67.3, kick 28,
jump 34; the CMA-ES pseudo ground truth of tracked states (16384 pairs of 13 clips, `dataset.states:
tracked`, `cmaes.spread: widths`, sigma0 0.25; its std ends at 0.18 w in every coordinate) at scale 1:
walk 38.3 mm, run 0/2 (12 of 25), kick 26, jump 37.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from mocon.body import load_body_model
from mocon.control.dynamics import SimDynamics
from mocon.control.samplers import make_sampler, sampling_widths
from mocon.control.tracker import Tracker, TrackSettings
from mocon.fileio import atomic_path
from mocon.formats.deepmimic import load_deepmimic
from mocon.prior.dataset import prior_config


def beam_pairs(tr: Tracker, seed: int, min_std: float, free: np.ndarray
               ) -> tuple[dict[str, np.ndarray], bool, int]:  # fmt: skip
    """One trial of ``tr`` (set up on a clip): its beam's pairs and targets (module text; ``free``: the
    sampled coordinates), success, frames reached."""
    kept: dict[str, object] = {}
    result = tr.run_trial(seed, checkpoint=lambda st: kept.__setitem__("state", st))
    beams = kept["state"].beams  # type: ignore[attr-defined]
    rows: dict[str, list[np.ndarray]] = {k: [] for k in ("state", "ref_state", "base", "mu", "std", "frame")}
    for t in range(1, len(beams)):
        b, prev = beams[t], beams[t - 1]
        mu = b.corrections.mean(axis=0)
        std = np.where(free, np.maximum(b.corrections.std(axis=0), min_std), min_std)
        for parent in b.parents:
            rows["state"].append(prev.states[parent])
            rows["ref_state"].append(tr.ref_states[t])
            rows["base"].append(tr.base_targets[t])
            rows["mu"].append(mu)
            rows["std"].append(std)
            rows["frame"].append(np.asarray(t))
    return {k: np.asarray(v) for k, v in rows.items()}, result.success, result.frames_done


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out")
    ap.add_argument("clips", nargs="+")
    ap.add_argument("-n", type=int, default=1000)
    ap.add_argument("-k", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = prior_config()
    settings = TrackSettings.from_config(num_samples=a.n, num_saved=a.k)
    meta = {"clips": a.clips, "pseudo_gt": "beam", "n": a.n, "k": a.k, "seed": a.seed,
            "settings": {**cfg["dataset"], "target_lead": settings.target_lead}}  # fmt: skip
    (out / "meta.json").write_text(json.dumps(meta, indent=1))
    w = sampling_widths()
    dyn = SimDynamics.create(load_body_model("free"), nthread=a.threads)
    try:
        for i, clip in enumerate(a.clips):
            path = out / f"shard_{i:05d}.npz"
            if path.is_file():
                continue
            tr = Tracker(dyn, make_sampler("uniform"), settings)
            tr.setup(load_deepmimic(clip, fps=float(cfg["dataset"]["fps"]), body=dyn.body), None)
            arrays, success, frames = beam_pairs(tr, a.seed, float(cfg["dataset"]["min_std"]), w > 0)
            n = len(arrays["frame"])
            arrays.update(ref_joints=dyn.features(arrays["ref_state"]).joints, best=arrays["mu"],
                          zero_loss=np.zeros(n), best_loss=np.zeros(n), mean_loss=np.zeros(n),
                          clip=np.array([clip] * n))  # fmt: skip
            with atomic_path(path) as tmp, open(tmp, "wb") as fh:
                np.savez(fh, **arrays)
            ratio = np.median(arrays["std"][:, w > 0] / w[w > 0])
            print(f"{clip}: success {success}, {frames} frames, {n} pairs, kept std {ratio:.3f} w",
                  flush=True)
    finally:
        dyn.close()


if __name__ == "__main__":
    main()
