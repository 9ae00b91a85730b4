"""The camera estimate (mocon.kinematic.camera_estimate) on synthetic views of a DeepMimic walk.

Each case is a virtual camera (height, pitch, focal length, distance, azimuth) looking at the walk with
Gaussian pixel noise and drop-outs; prints the true and estimated height, pitch, roll and focal length
and which of them the keypoints did not determine (held at the prior).
``--fit I ..`` also fits the walk of cases I .. (shipped fit.yaml, ground plane) with the true camera, the
estimated one and the old default (level, 1 m up, image-size focal length) and prints MPJPE / PA-MPJPE
(mm; root-relative joints in each fit's own camera frame, so the gauge of the estimate's world, its
heading and position on the ground, does not count) and the error of the pelvis position in the camera
frame (mm, the depth mostly).

    python experiments/camera_estimate_synthetic.py --noise 3
    python experiments/camera_estimate_synthetic.py --noise 3 --fit 3 7 8
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from mocon.body import load_body_model
from mocon.eval.metrics import mpjpe, pa_mpjpe
from mocon.formats.deepmimic import load_deepmimic
from mocon.kinematic import synthetic
from mocon.kinematic.camera import Camera, fov_focal
from mocon.kinematic.camera_estimate import estimate_camera
from mocon.kinematic.fit import FitConfig, fit
from mocon.kinematic.scene import plane_mesh

# (camera height m, pitch deg, focal / image-size guess, distance m, azimuth deg)
CASES = [
    (0.8, 0.0, 1.0, 4.0, -60.0),
    (1.0, 3.0, 1.3, 4.0, -60.0),
    (1.2, 6.0, 0.8, 4.0, -120.0),
    (1.5, 10.0, 1.0, 4.0, -45.0),
    (1.6, 12.0, 1.2, 4.0, -135.0),
    (2.0, 20.0, 0.8, 3.3, -60.0),
    (2.0, 25.0, 0.75, 2.6, -120.0),
    # walks across the view at one distance (module docstring): the height is not determined
    (1.5, 10.0, 1.0, 4.0, -90.0),
    (1.2, 0.0, 1.0, 4.5, -90.0),  # the standard test camera's height (synthetic.orbit_camera)
    (1.0, 5.0, 1.0, 4.0, -90.0),
    (2.0, 20.0, 1.0, 4.0, -90.0),
    (2.5, 30.0, 0.8, 5.0, -90.0),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clip", default="walk")
    ap.add_argument("--noise", type=float, default=3.0, help="pixel noise std")
    ap.add_argument("--dropout", type=float, default=0.05)
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--fit", type=int, nargs="*", default=[], help="fit cases I.. with the three cameras")
    args = ap.parse_args()
    torch.set_num_threads(1)
    body = load_body_model("free")
    m = synthetic.place_on_ground(load_deepmimic(args.clip, fps=30.0, body=body), body)
    joints = synthetic.pose(m, body).joints.numpy()
    f0 = fov_focal(1280, 720)
    errs = []
    for h, pitch, fs, dist, az in CASES:
        cam = synthetic.pitched_camera(joints, dist, az, h, pitch, fs * f0)
        for seed in range(args.seeds):
            obs = synthetic.observe(m, body, cam, noise_px=args.noise, dropout=args.dropout, seed=seed)
            t = time.perf_counter()
            est = estimate_camera(obs.keypoints, cam.width, cam.height, body)
            dt = time.perf_counter() - t
            e = (est.height_m / h - 1, est.pitch_deg - pitch, est.roll_deg, est.focal_px / cam.focal - 1)
            errs.append(e)
            print(f"h {h:.1f} pitch {pitch:4.1f} f {cam.focal:6.0f} d {dist} az {az:6.1f} | est h "
                  f"{est.height_m:.2f} ({100 * e[0]:+5.1f}%) pitch {est.pitch_deg:5.1f} ({e[1]:+5.1f}) roll "
                  f"{est.roll_deg:+5.1f} f {est.focal_px:6.0f} ({100 * e[3]:+5.1f}%) "
                  f"rms {est.rms_px:4.1f} px {est.frames} fr ({dt:.2f} s) held {', '.join(est.held) or '-'}")
            if len(errs) - 1 in args.fit and seed == 0:
                compare_fits(obs, body, est.camera)
    a = np.abs(np.array(errs))
    print(f"max |error|: height {100 * a[:, 0].max():.1f}%, pitch {a[:, 1].max():.1f} deg, roll "
          f"{a[:, 2].max():.1f} deg, focal {100 * a[:, 3].max():.1f}%")


def compare_fits(obs: synthetic.Observation, body, estimated: Camera) -> None:
    true = obs.camera
    gt = true.to_camera(obs.joints)
    default = Camera.default_for_image(true.width, true.height)
    cams = {"true": true, "estimated": estimated, "default": default}
    for name, cam in cams.items():
        t = time.perf_counter()
        res = fit(obs.keypoints, cam, body, fps=obs.fps, scene=plane_mesh(0.0), config=FitConfig.default(),
                  progress=False)  # fmt: skip
        j = cam.to_camera(synthetic.pose(res.motion, body).joints.numpy())
        root = 1000 * np.linalg.norm(j[:, 0] - gt[:, 0], axis=-1).mean()
        print(f"  fit with the {name:>9s} camera: MPJPE {mpjpe(j, gt):6.1f} PA-MPJPE {pa_mpjpe(j, gt):6.1f} "
              f"pelvis {root:6.0f} mm ({time.perf_counter() - t:.0f} s)")


if __name__ == "__main__":
    main()
