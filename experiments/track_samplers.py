"""Success rate and quality of the samplers on DeepMimic clips, flat ground (not part of the tests).

    python experiments/track_samplers.py [--clips walk run jump kick] [--samplers none uniform gaussian cmaes]
        [--trials 3] [-n 1000 -k 20] [--frames 0] [--retarget ik|dir]

Per clip and sampler: success over the trials, and for the best trial MPJPE to the reference (mm),
e_S (smoothness), foot skating and ground penetration from ``mocon.eval.metrics``. Prints one line
per (clip, sampler) and a final line of name=value pairs.
"""

from __future__ import annotations

import argparse
import time

from mocon.body import load_body_model
from mocon.control.dynamics import SimDynamics
from mocon.control.samplers import make_sampler
from mocon.control.tracker import Tracker, TrackSettings
from mocon.eval import metrics
from mocon.formats.deepmimic import load_deepmimic


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--clips", nargs="+", default=["walk", "run", "jump", "kick"])
    ap.add_argument("--samplers", nargs="+", default=["none", "uniform", "gaussian", "cmaes"])
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("-n", type=int, default=1000)
    ap.add_argument("-k", type=int, default=20)
    ap.add_argument("--frames", type=int, default=0, help="truncate clips (0: whole clip)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--retarget", choices=["ik", "dir"], default="ik",
                    help="ik: foot-preserving (body=FreeBody); dir: bone directions (rest=)")  # fmt: skip
    ap.add_argument("--generations", type=int, default=0, help="CMA-ES generations (0: control.yaml)")
    a = ap.parse_args()
    body = load_body_model("free")
    dyn = SimDynamics.create(body, nthread=a.threads)
    pairs = []
    for clip in a.clips:
        ref = (
            load_deepmimic(clip, fps=30, body=body)
            if a.retarget == "ik"
            else load_deepmimic(clip, fps=30, rest=dyn.character.rest_joints)
        )
        if a.frames:
            ref = ref.slice(0, a.frames)
        for name in a.samplers:
            pd = name == "none"
            st = TrackSettings.from_config(
                num_samples=1 if pd else a.n, num_saved=1 if pd else a.k, max_restarts=0 if pd else None
            )
            t0 = time.time()
            over = {"generations": a.generations} if name == "cmaes" and a.generations else None
            tr = Tracker(dyn, make_sampler(name, over), st)
            r = tr.track(ref, trials=1 if pd else a.trials, seed=0)
            secs = time.time() - t0
            f = r.best.frames_done
            sim_j = dyn.features(r.best.states).joints
            ref_j = tr.ref_feat.joints[:f]  # the tracked reference (grounded when configured)
            mp = metrics.mpjpe(sim_j, ref_j)  # mm, root-relative
            es = metrics.smoothness_error(sim_j, ref_j)[0] if f > 3 else float("nan")
            skate = metrics.foot_skating(sim_j, fps=30.0) if f > 2 else float("nan")
            pen = metrics.ground_penetration(sim_j)
            print(
                f"{clip} {name}: success {sum(t.success for t in r.trials)}/{len(r.trials)} "
                f"frames {f}/{ref.num_frames} restarts {[t.restarts for t in r.trials]} mpjpe {mp:.1f} "
                f"e_s {es:.2f} skate {skate:.3f} (reference {metrics.foot_skating(ref_j, fps=30.0):.3f}) "
                f"pen {pen:.1f}mm {secs:.0f}s",
                flush=True,
            )
            pairs.append(f"{clip}_{name}_success={r.success_rate:.2f}")
    dyn.close()
    print(" ".join(pairs))


if __name__ == "__main__":
    main()
