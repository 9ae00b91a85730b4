"""Samples per frame against success: the neural prior against the KL-only prior and the baselines.

    python bench/prior_efficiency.py [--clips kick jump] [--budgets 50 100 200 500 1000]
        [--samplers prior kl uniform gaussian cmaes] [--trials 10] [-k 20] [--threads 2] [--seed 0]
        [--weights PRIOR.pt] [--kl-weights PRIOR_KL.pt] [--sigma-scale S] [--explore E] [--no-cmaes-full]
        [--frames F]

Issue 14's table. Each clip (by default DeepMimic's kick and jump, the two kinds of motion held apart
from the shipped prior's training, ``scripts/train_default_prior.sh``; a FreeBody ``.npz`` such as a
held-apart real capture works too) is tracked ``--trials`` times by each sampler at each budget of N
samples per frame, K start states kept (``bench/fidelity.py``'s ``track_clip``: the same reference
preparation, metrics and seeds). ``prior`` is the two-branch prior (``--weights``, the shipped
``prior.pt`` by default), ``kl`` the KL-only prior (``--kl-weights``, the shipped ``prior_kl.pt``), both
drawing at ``--sigma-scale`` times the encoder's sigma (``prior.yaml``'s ``sampler.sigma_scale`` when
not given).
CMA-ES gets the same rollouts, ``max(1, N // (K * popsize))`` generations of its popsize per start state
(so at small N it runs under budget: one generation is K * popsize rollouts), and, unless
``--no-cmaes-full``, one row at its full ``control.yaml`` generations (``cmaes_full``). Per clip, sampler
and N: success over the trials and, over the successful trials (all when none succeeded),
root-relative MPJPE, e_S and e_fz (mm) and foot skating beside the clip's own, frames reached and seconds
per frame. Trials take ~0.3-1.5 s per
frame per 1000 samples on 2 cores: the default table is hours; ``--budgets 200 1000 --trials 2`` is a
quick look. Last line: ``name=value`` pairs ``<clip>_<sampler>_<N>_success=...`` and ``..._mpjpe=...``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from fidelity import track_clip
from mocon import config
from mocon.body import load_body_model
from mocon.control.dynamics import SimDynamics
from mocon.control.samplers import Sampler, make_sampler
from mocon.prior.sampler import PriorSampler, default_weights


def build(name: str, n: int, k: int, a: argparse.Namespace) -> Sampler:
    """The sampler ``name`` at budget ``n`` (CMA-ES: generations of the same rollouts; ``cmaes_full``:
    its ``control.yaml`` generations)."""
    if name == "cmaes_full":
        return make_sampler("cmaes")
    if name == "prior":
        return PriorSampler(a.weights, sigma_scale=a.sigma_scale, explore=a.explore)
    if name == "kl":
        return PriorSampler(a.kl_weights, sigma_scale=a.sigma_scale, explore=a.explore)
    if name == "cmaes":
        popsize = int(config.load("control")["samplers"]["cmaes"]["popsize"])
        return make_sampler("cmaes", {"generations": max(1, n // (k * popsize))})
    return make_sampler(name)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clips", nargs="+", default=["kick", "jump"])
    ap.add_argument("--budgets", nargs="+", type=int, default=[50, 100, 200, 500, 1000])
    ap.add_argument("--samplers", nargs="+", default=["prior", "kl", "uniform", "gaussian", "cmaes"])
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("-k", type=int, default=20)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--weights", default=str(default_weights()))
    ap.add_argument("--kl-weights", default=str(Path(default_weights()).with_name("prior_kl.pt")))
    ap.add_argument("--sigma-scale", type=float, default=None)
    ap.add_argument("--explore", type=float, default=None, help="the priors' uniform share (prior.yaml)")
    ap.add_argument("--no-cmaes-full", action="store_true")
    ap.add_argument("--frames", type=int, default=0, help="track only the first F frames of each clip")
    a = ap.parse_args()
    scale = a.sigma_scale if a.sigma_scale is not None else config.load("prior")["sampler"]["sigma_scale"]
    print(f"setting: K={a.k} trials={a.trials} threads={a.threads} seed={a.seed} sigma_scale={scale} "
          f"explore={a.explore} frames={a.frames} weights={a.weights} kl_weights={a.kl_weights}",
          flush=True)  # fmt: skip
    print("clip | sampler | N | success | frames | MPJPE mm | e_S mm | e_fz mm | skating (clip) | s/frame")
    runs = [(name, n) for name in a.samplers for n in a.budgets]
    if "cmaes" in a.samplers and not a.no_cmaes_full:
        runs.append(("cmaes_full", max(a.budgets)))
    dyn = SimDynamics.create(load_body_model("free"), nthread=a.threads)
    pairs = []
    try:
        for clip in a.clips:
            tag = Path(clip).stem
            for name, n in runs:
                r = track_clip(dyn, clip, build(name, n, a.k, a), a.trials, n, a.k, a.seed, frames=a.frames)
                print(f"{tag} | {name} | {n} | {r['success'] * a.trials:.0f}/{a.trials} | "
                      f"{r['frames']:.0f}/{r['num_frames']:.0f} | {r['mpjpe']:.1f} | {r['e_s']:.2f} | "
                      f"{r['e_fz']:.1f} | {r['skate']:.2f} ({r['clip_skate']:.2f}) | {r['s_per_frame']:.2f}",
                      flush=True)  # fmt: skip
                key = f"{tag}_{name}_{n}"
                pairs += [f"{key}_success={r['success']:.2f}", f"{key}_mpjpe={r['mpjpe']:.1f}"]
    finally:
        dyn.close()
    print(" ".join(pairs))


if __name__ == "__main__":
    main()
