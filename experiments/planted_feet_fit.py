"""The fit's plant term (mocon.kinematic.fit.plant_term) on the DeepMimic walk seen by street cameras.

Each view's keypoints (Gaussian noise, 5% drop-outs, the true camera) are fitted with the shipped
configuration and the plant term at each ``--weights`` value in every stage (0: without it; at any
image scale, where the shipped fit has it below ``plant_max_scale`` only), on a
ground plane (SDF ``--sdf-resolution``). Prints per view and weight the world MPJPE (no root
alignment), MPJPE, PA-MPJPE (mm), the fitted ankle's median horizontal speed in the frames where the
true ankle stands (m/s) and the lower toe joint's median height (m; the truth's ~0.03), and the
planted-foot detector's precision and recall against those frames.

    python experiments/planted_feet_fit.py [--views far21 far15 near] [--weights 0 1e4 1e5]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from mocon.body import load_body_model
from mocon.eval.metrics import mpjpe, pa_mpjpe
from mocon.formats.deepmimic import load_deepmimic
from mocon.kinematic import synthetic
from mocon.kinematic.camera import fov_focal
from mocon.kinematic.fit import FitConfig, fit
from mocon.kinematic.scene import plane_mesh
from mocon.kinematic.stance import planted_feet

# name: (distance m, height m, pitch deg, focal px, noise px); azimuth -60 deg
VIEWS = {
    "far21": (21.0, 6.0, 19.0, 960.0, 3.0),  # vtest.avi's street: the person ~65 px tall
    "far21n1": (21.0, 6.0, 19.0, 960.0, 1.0),
    "far15": (15.0, 4.0, 12.0, fov_focal(1280, 720), 2.0),  # experiments/far_camera_capture.py
    "near": (4.4, 1.5, 5.0, fov_focal(1280, 720), 2.0),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--views", nargs="+", default=list(VIEWS), choices=list(VIEWS))
    ap.add_argument("--weights", type=float, nargs="+", default=[0.0, 1e4, 1e5])
    ap.add_argument("--sdf-resolution", type=int, default=64)
    args = ap.parse_args()
    body = load_body_model("free")
    walk = synthetic.place_on_ground(load_deepmimic("walk", fps=30.0, body=body), body)
    truth = synthetic.pose(walk, body).joints.numpy()
    ankles = truth[:, [7, 8]]
    speed = np.linalg.norm(np.diff(ankles[..., :2], axis=0), axis=-1) * 30.0
    still = (speed < 0.2) & (ankles[1:, :, 2] < ankles[..., 2].min() + 0.03)
    headline: list[str] = []
    for view in args.views:
        distance, height, pitch, focal, noise = VIEWS[view]
        cam = synthetic.pitched_camera(truth, distance, -60.0, height, pitch, focal)
        obs = synthetic.observe(walk, body, cam, noise_px=noise, dropout=0.05, seed=0)
        cfg0 = FitConfig.default(sdf_resolution=args.sdf_resolution)
        seen = planted_feet(obs.keypoints, 30.0, cfg0.plant_speed, cfg0.plant_window,
                            cfg0.plant_min_duration, cfg0.min_confidence)[1:]  # fmt: skip
        hit = (seen & still).sum()
        print(f"{view}: {distance:g} m away, {height:g} m up, {pitch:g} deg down, f {focal:.0f} px, "
              f"{noise:g} px noise; planted feet seen: precision {hit / max(1, seen.sum()):.2f}, "
              f"recall {hit / max(1, still.sum()):.2f}")  # fmt: skip
        for weight in args.weights:
            # at any image scale (fit.yaml's plant_max_scale would leave the nearer views without it)
            cfg = FitConfig.default(sdf_resolution=args.sdf_resolution, plant_max_scale=math.inf)
            for stage in cfg.stages:
                stage.plant = weight
            r = fit(obs.track(), cam, body, scene=plane_mesh(0.0), config=cfg, progress=False)
            j = synthetic.pose(r.motion, body).joints.numpy()
            glide = np.linalg.norm(np.diff(j[:, [7, 8], :2], axis=0), axis=-1) * 30.0
            toe = float(np.median(j[:, [10, 11], 2].min(axis=1)))
            world, rel, pa = mpjpe(j, truth, root=None), mpjpe(j, truth), pa_mpjpe(j, truth)
            print(f"  plant {weight:g}: world / MPJPE / PA-MPJPE {world:.0f} / {rel:.1f} / {pa:.1f} mm, "
                  f"still-ankle speed {np.median(glide[still]):.2f} m/s, lower toe {toe:.3f} m")  # fmt: skip
            headline += [f"{view}_{weight:g}_world={world:.1f}", f"{view}_{weight:g}_mpjpe={rel:.1f}"]
    print(" ".join(headline))


if __name__ == "__main__":
    main()
