"""``make demo``'s job with the person far from a raised camera: how the capture fares when the person is
small in the image.

The DeepMimic walk (FreeBody, on the ground) is seen by a street-style camera (``--height`` m up,
``--pitch`` deg down, ``--distance`` m away at ``--azimuth`` deg, the image-size focal length of a 1280 x
720 image) with 2 px noise and 5% drop-outs, and captured as ``mocon capture`` does with the true camera
(``CaptureOptions``: default fit, default sampler, one trial per seed). Prints per seed and as means the
rows of ``metrics.json`` against the truth (MPJPE / PA-MPJPE / e_S / e_fz mm, foot skating) for the
physical motion and the fitted reference. At the defaults the person is ~165 px tall (98 px/m at the
pelvis) against ``make demo``'s ~560 px (333 px/m).

    python experiments/far_camera_capture.py OUT --seeds 0 1 2 3 [--distance 15]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from mocon.body import load_body_model
from mocon.formats.deepmimic import load_deepmimic
from mocon.formats.keypoints import write_kp_json
from mocon.kinematic import synthetic
from mocon.kinematic.camera import fov_focal
from mocon.pipeline.capture import CaptureOptions, capture

ROWS = ("physical (ours)", "kinematic reference, as fitted")
FIELDS = ("mpjpe", "pa_mpjpe", "e_s", "e_fz", "foot_skating")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", type=Path)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--distance", type=float, default=15.0)
    ap.add_argument("--azimuth", type=float, default=-60.0)
    ap.add_argument("--height", type=float, default=4.0)
    ap.add_argument("--pitch", type=float, default=12.0)
    args = ap.parse_args()
    body = load_body_model("free")
    truth = synthetic.place_on_ground(load_deepmimic("walk", fps=30.0, body=body), body)
    joints = synthetic.pose(truth, body).joints.numpy()
    cam = synthetic.pitched_camera(joints, args.distance, args.azimuth, args.height, args.pitch,
                                   fov_focal(1280, 720))  # fmt: skip
    obs = synthetic.observe(truth, body, cam, noise_px=2.0, dropout=0.05, seed=0)
    print(f"camera {args.height} m up, {args.pitch} deg down, the walk {args.distance} m away at "
          f"{args.azimuth} deg; seeds {args.seeds}")  # fmt: skip
    table: dict[str, list[list[float]]] = {row: [] for row in ROWS}
    for seed in args.seeds:
        out = args.out / f"seed_{seed}"
        kp, cp = out / "observation" / "keypoints.json", out / "observation" / "camera.json"
        if not kp.is_file():
            write_kp_json(kp, obs.track())
            obs.camera.save(cp)
        opts = CaptureOptions(camera=cp, trials=1, seed=seed, render=False, progress=False)
        capture(kp, out, opts, ground_truth=truth)
        metrics = json.loads((out / "metrics.json").read_text())
        for row in ROWS:
            values = [float(metrics["rows"][row][f]) for f in FIELDS]
            table[row].append(values)
            print(f"seed {seed} {row}: " + " / ".join(f"{v:.2f}" for v in values)
                  + f", success {metrics['success_rate']:.0%}")  # fmt: skip
    means = {row: np.mean(table[row], axis=0) for row in ROWS}
    for row in ROWS:
        values = " / ".join(f"{v:.2f}" for v in means[row])
        print(f"mean {row}: MPJPE / PA-MPJPE / e_S / e_fz / skating {values}")
    phys, ref = means[ROWS[0]], means[ROWS[1]]
    print(" ".join(f"{name}={phys[i]:.2f}" for i, name in enumerate(FIELDS))
          + " " + " ".join(f"ref_{name}={ref[i]:.2f}" for i, name in enumerate(FIELDS)))  # fmt: skip


if __name__ == "__main__":
    main()
