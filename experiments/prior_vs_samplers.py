"""The neural prior against uniform, Gaussian and CMA-ES sampling at equal samples per frame.

Part 1 (one frame, held-apart pairs of a `mocon prior-data` directory, e.g. kick + jump): for every
pair each sampler draws ``n`` corrections from the pair's start state; the rollouts are scored with
L_sam. Reported per sampler and ``n``: mean L_sam of the best candidate (what the tracker keeps), mean
L_sam of all valid candidates, and the success rate = pairs whose best candidate did not fall (root and
head above 0.6 of the reference height, mean joint error <= 0.35 m: the tracker's criteria).
CMA-ES at ``n`` samples runs ``max(1, n // popsize)`` generations of popsize 6.

Part 2 (``--track``): whole held-apart clips tracked by :class:`mocon.control.tracker.Tracker` with
each sampler at N samples per frame (``--track-n``, several values give the samples each sampler needs
for a success rate), K = 10; CMA-ES gets N / 60 generations (N rollouts per frame); success rate over
``--trials`` trials, mean frames reached and mean L_sam.

    .venv/bin/python experiments/prior_vs_samplers.py out/prior_data/heldout --weights DIR [--n 50 200]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from mocon.control.samplers import CMAESSampler, ReferenceFrame, make_sampler
from mocon.prior.dataset import load_dataset, make_dynamics, score_corrections
from mocon.prior.sampler import PriorSampler

HEAD = 15


def fallen(dyn, roll, ref_states: np.ndarray) -> np.ndarray:
    ref = dyn.features(ref_states)
    f = roll.features
    m = f.joints.shape[0] // ref.joints.shape[0]
    rj = np.repeat(ref.joints, m, axis=0)
    ok = (f.joints[:, 0, 2] >= 0.6 * rj[:, 0, 2]) & (f.joints[:, HEAD, 2] >= 0.6 * rj[:, HEAD, 2])
    ok &= np.linalg.norm(f.joints - rj, axis=-1).mean(1) <= 0.35
    return ~ok


def one_frame(dyn, sampler, states, refs, bases, n, rng):
    best, mean, success = [], [], []
    for i in range(len(states)):
        s, r, b = states[i : i + 1], refs[i : i + 1], bases[i : i + 1]
        frame = ReferenceFrame(index=i, pose=r[0, 6:57], state=r[0])
        if isinstance(sampler, CMAESSampler):
            sampler.rounds = max(1, n // sampler.popsize)
            sampler.reset()
            losses, falls = [], []
            for _ in range(sampler.rounds):
                dq = sampler.propose(s, frame, sampler.popsize, rng)
                loss, roll = score_corrections(dyn, s, r, b, dq)
                sampler.observe(dq, loss)
                losses.append(loss[0])
                falls.append(fallen(dyn, roll, r))
            loss, fall = np.concatenate(losses), np.concatenate(falls)
        else:
            dq = sampler.propose(s, frame, n, rng)
            loss, roll = score_corrections(dyn, s, r, b, dq)
            loss, fall = loss[0], fallen(dyn, roll, r)
        ok = np.isfinite(loss)
        j = int(np.argmin(np.where(ok, loss, np.inf)))
        best.append(loss[j] if ok.any() else np.nan)
        mean.append(loss[ok].mean() if ok.any() else np.nan)
        success.append(bool(ok.any() and not fall[j]))
    return np.nanmean(best), np.nanmean(mean), float(np.mean(success))


def samplers(weights: Path, scales: list[float] | None = None):
    """The samplers compared; corrections of all of them are relative to the tracker's base target
    (``control.yaml`` target_lead), as the data's ``base`` (the prior shifts by its weights' lead)."""
    out = {
        "uniform": make_sampler("uniform"),
        "gaussian": make_sampler("gaussian"),
        "cmaes": CMAESSampler(popsize=6, generations=1, sigma0=0.01, warm_start=False),
        "prior": PriorSampler(weights / "prior_two-branch.pt"),
    }
    if (weights / "prior_kl.pt").is_file():
        out["prior w/o two-branch"] = PriorSampler(weights / "prior_kl.pt")
    for sc in scales or []:  # other sigma scales of the prior (prior.yaml sampler.sigma_scale)
        out[f"prior sigma x{sc:g}"] = PriorSampler(weights / "prior_two-branch.pt", sigma_scale=sc)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("data", type=Path, help="held-apart prior-data directory")
    ap.add_argument("--weights", type=Path, required=True, help="weights dir with prior_two-branch.pt")
    ap.add_argument("--n", type=int, nargs="*", default=[50, 200, 1000], help="none: skip part 1")
    ap.add_argument("--pairs", type=int, default=48)
    ap.add_argument("--track", nargs="*", default=None, help="clips to track (e.g. kick jump)")
    ap.add_argument("--track-n", type=int, nargs="+", default=[200], help="N per frame (several: a row each)")
    ap.add_argument("--trials", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", nargs="*", default=None, help="part 2: only these samplers (names as printed)")
    ap.add_argument("--prior-scales", type=float, nargs="*", default=[], help="part 1: more sigma scales")
    a = ap.parse_args()
    dyn = make_dynamics(nthread=2)
    data = load_dataset(a.data)
    states, refs, bases = data["state"][: a.pairs], data["ref_state"][: a.pairs], data["base"][: a.pairs]
    print(f"{len(states)} held-apart pairs from {sorted(set(data['clip'][: a.pairs]))}; "
          f"CMA-ES pseudo GT (30 gen x 6): best L_sam {data['best_loss'][: a.pairs].mean():.3f}, "
          f"dq=0: {np.minimum(data['zero_loss'][: a.pairs], 1e6).mean():.3f}")  # fmt: skip
    print("| sampler | n | best L_sam | mean L_sam | success |\n|---|---|---|---|---|")
    for n in a.n:
        for name, smp in samplers(a.weights, a.prior_scales).items():
            t0 = time.time()
            b, m, s = one_frame(dyn, smp, states, refs, bases, n, np.random.default_rng(a.seed))
            print(
                f"| {name} | {n} | {b:.3f} | {m:.3f} | {100 * s:.0f}% |  ({time.time() - t0:.0f} s)",
                flush=True,
            )
    if a.track:
        from mocon.control.tracker import Tracker, TrackSettings
        from mocon.formats.deepmimic import load_deepmimic

        print("\n| sampler | clip | N | success | frames | mean L_sam | s |\n|---|---|---|---|---|---|---|")
        for clip in a.track:
            motion = load_deepmimic(clip, fps=30, body=dyn.body)
            for n in a.track_n:
                for name, smp in samplers(a.weights).items():
                    if a.only is not None and name not in a.only:
                        continue
                    if isinstance(smp, CMAESSampler):  # n rollouts per frame: n / (K popsize) generations
                        smp = make_sampler("cmaes", {"generations": max(1, n // 60)})
                    st = TrackSettings.from_config(num_samples=n, num_saved=10)
                    t0 = time.time()
                    res = Tracker(dyn, smp, st).track(motion, trials=a.trials, seed=a.seed)
                    ml = np.mean([t.mean_loss for t in res.trials])
                    frames = np.mean([t.frames_done for t in res.trials])
                    print(
                        f"| {name} | {clip} | {n} | {100 * res.success_rate:.0f}% | {frames:.1f} "
                        f"| {ml:.3f} | {time.time() - t0:.0f} |",
                        flush=True,
                    )
    dyn.close()


if __name__ == "__main__":
    main()
