"""Tracking fidelity: how close the physical motion is to the clip it tracks, per clip and sampler.

    python bench/fidelity.py [--clips walk run jump kick punch dance_a spinkick cartwheel]
        [--samplers uniform gaussian cmaes] [--trials 10] [-n 1000 -k 20] [--threads 2] [--seed 0]
        [--sampler cmaes] [--per-trial]
    python bench/fidelity.py --clips out/real_motion/*.npz --frames 90   # real captures, see below

Each clip (DeepMimic, retargeted onto FreeBody, or a FreeBody motion file ``.npz`` such as the real
captures ``scripts/fetch_real_motion.py`` writes; prepared as the tracker prepares a reference: 30 Hz,
stance grounding) is tracked ``--trials`` times per sampler with seeds seed, seed+1, ... Per clip and
sampler: success over the trials; over the successful trials (all trials when none succeeded) the mean
root-relative MPJPE against the clip (mm), world MPJPE (W-MPJPE: no root alignment, so a body that drifts
off the clip's path counts), e_S (mm/frame), e_fz (foot height error, mm), foot skating (share of contact
frame pairs sliding faster than 0.1 m/s) beside the clip's own, ground penetration (mean depth of the
lowest foot-box point below the floor, mm), seconds per frame and restarts per trial; frames: the mean
over the trials of the frames reached. Timings are per sampler on the same machine in the same run;
compare them as ratios. The last line has the ``name=value`` pairs of ``--sampler`` (the default sampler
of ``config/control.yaml`` when not given): ``walk_mpjpe=... walk_success=...``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from mocon.body import load_body_model
from mocon.control.dynamics import SimDynamics
from mocon.control.samplers import Sampler, default_sampler, make_sampler
from mocon.control.tracker import Tracker, TrackSettings
from mocon.eval import metrics
from mocon.formats.reference import load_reference

CLIPS = ("walk", "run", "jump", "kick", "punch", "dance_a", "spinkick", "cartwheel")


def track_clip(dyn: SimDynamics, clip: str, sampler: str | Sampler, trials: int, n: int, k: int, seed: int,
               frames: int = 0, per_trial: bool = False) -> dict[str, float]:  # fmt: skip
    """The table row of one clip and sampler (a name of ``config/control.yaml`` or a sampler; see the
    module docstring); ``per_trial`` prints a line per trial as well (seed, success, frames, MPJPE,
    W-MPJPE, e_fz), to compare settings trial by trial."""
    body = dyn.body
    ref = load_reference(clip, body=body)
    if frames:
        ref = ref.slice(0, frames)
    st = TrackSettings.from_config(num_samples=n, num_saved=k)
    tr = Tracker(dyn, make_sampler(sampler) if isinstance(sampler, str) else sampler, st)
    tr.setup(ref, None)
    rows = []
    for i in range(trials):
        t0 = time.perf_counter()
        r = tr.run_trial(seed + i)
        secs = time.perf_counter() - t0
        f = r.frames_done
        sim_j = dyn.features(r.states).joints
        ref_j = tr.clip_feat.joints[:f]
        rows.append({
            "success": float(r.success),
            "mpjpe": metrics.mpjpe(sim_j, ref_j),
            "w_mpjpe": metrics.mpjpe(sim_j, ref_j, root=None),
            "e_fz": metrics.foot_height_error(sim_j, ref_j),
            "e_s": metrics.smoothness_error(sim_j, ref_j)[0] if f > 2 else np.nan,
            "skate": metrics.foot_skating(sim_j, fps=st.sampling_hz) if f > 2 else np.nan,
            "pen": float(np.mean(np.maximum(-dyn.foot_lows(r.states).min(axis=1), 0.0)) * metrics.MM),
            "s_per_frame": secs / max(1, f - 1 + r.restarts * st.restart_back),
            "restarts": float(r.restarts),
            "frames": float(f),
        })  # fmt: skip
        if per_trial:
            r0 = rows[-1]
            print(f"  {clip} {tr.sampler.name} seed {seed + i}: success {r.success}, {f} frames, "
                  f"MPJPE {r0['mpjpe']:.1f}, W-MPJPE {r0['w_mpjpe']:.1f}, e_fz {r0['e_fz']:.1f} mm",
                  flush=True)
    ok = [r for r in rows if r["success"]] or rows
    keys = ("mpjpe", "w_mpjpe", "e_s", "e_fz", "skate", "pen")
    out = {key: float(np.nanmean([r[key] for r in ok])) for key in keys}
    out["success"] = float(np.mean([r["success"] for r in rows]))
    out["s_per_frame"] = float(np.mean([r["s_per_frame"] for r in rows]))
    out["restarts"] = float(np.mean([r["restarts"] for r in rows]))
    out["frames"] = float(np.mean([r["frames"] for r in rows]))
    out["clip_skate"] = metrics.foot_skating(tr.clip_feat.joints, fps=st.sampling_hz)
    out["num_frames"] = float(tr.num_frames)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clips", nargs="+", default=list(CLIPS))
    ap.add_argument("--samplers", nargs="+", default=["uniform", "gaussian", "cmaes"])
    ap.add_argument("--sampler", default=None, help="sampler of the last line (default: control.yaml's)")
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("-n", type=int, default=1000)
    ap.add_argument("-k", type=int, default=20)
    ap.add_argument("--frames", type=int, default=0, help="truncate clips (0: whole clip)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--per-trial", action="store_true", help="print a line per trial too")
    a = ap.parse_args()
    headline = a.sampler or default_sampler()
    print(f"setting: N={a.n} K={a.k} trials={a.trials} threads={a.threads} seed={a.seed}", flush=True)
    print("clip | sampler | success | frames | MPJPE mm | W-MPJPE mm | e_S mm | e_fz mm | skating (clip) "
          "| pen mm | s/frame | restarts")
    dyn = SimDynamics.create(load_body_model("free"), nthread=a.threads)
    pairs = []
    try:
        for clip in a.clips:
            for name in a.samplers:
                r = track_clip(dyn, clip, name, a.trials, a.n, a.k, a.seed, a.frames, a.per_trial)
                print(
                    f"{clip} | {name} | {r['success'] * a.trials:.0f}/{a.trials} | "
                    f"{r['frames']:.0f}/{r['num_frames']:.0f} | {r['mpjpe']:.1f} | {r['w_mpjpe']:.1f} | "
                    f"{r['e_s']:.2f} | {r['e_fz']:.1f} | {r['skate']:.2f} ({r['clip_skate']:.2f}) | "
                    f"{r['pen']:.1f} | {r['s_per_frame']:.2f} | {r['restarts']:.1f}",
                    flush=True,
                )
                if name == headline:
                    tag = Path(clip).stem
                    pairs += [f"{tag}_success={r['success']:.2f}", f"{tag}_mpjpe={r['mpjpe']:.1f}",
                              f"{tag}_wmpjpe={r['w_mpjpe']:.1f}", f"{tag}_es={r['e_s']:.2f}",
                              f"{tag}_efz={r['e_fz']:.1f}", f"{tag}_skate={r['skate']:.2f}"]  # fmt: skip
    finally:
        dyn.close()
    print(" ".join(pairs) if pairs else f"sampler={headline} (not among --samplers)")


if __name__ == "__main__":
    main()
