"""MPJPE / PA-MPJPE of the kinematic fit (and of its initialisation) on synthetic views of DeepMimic clips.

Each clip is retargeted onto FreeBody, put on the ground, seen by a virtual camera 4.5 m away with
Gaussian pixel noise and random drop-outs, and fitted with the shipped 4-stage configuration (ground
plane interaction term in stage 4). Prints one line per clip and the mean: MPJPE / PA-MPJPE of the
initialisation and the fit, e_fz, and the depth of the lowest sole point below the ground (``pen``: the
mean over frames of the deepest, and ``max`` the deepest of all frames; mm).

    python experiments/fit_synthetic.py --clips walk run jump --frames 45 --noise 2 --iterations-scale 1 \
        --motion-prior default none

``--motion-prior`` lists the variants to compare: ``default`` (the shipped latent motion prior, trained
without walk, run and jump), ``none`` (pose-space prior ``||theta||^2``) or a weights path.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from mocon.body import load_body_model
from mocon.eval.metrics import foot_height_error, ground_penetration, mpjpe, pa_mpjpe
from mocon.formats.deepmimic import load_deepmimic
from mocon.kinematic import synthetic
from mocon.kinematic.fit import FitConfig, fit, foot_points
from mocon.kinematic.scene import plane_mesh


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clips", nargs="+", default=["walk", "run", "jump"])
    ap.add_argument("--frames", type=int, default=45)
    ap.add_argument("--noise", type=float, default=2.0, help="pixel noise std")
    ap.add_argument("--dropout", type=float, default=0.05)
    ap.add_argument("--iterations-scale", type=float, default=1.0)
    ap.add_argument("--sdf-resolution", type=int, default=128)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--no-scene", action="store_true", help="no ground-plane interaction term")
    ap.add_argument("--motion-prior", nargs="+", default=["default", "none"], help="variants to compare")
    ap.add_argument("--latent-prior-scale", type=float, default=None)
    ap.add_argument("--interaction-scale", type=float, default=None)
    ap.add_argument("--sigma", type=float, default=None, help="Geman-McClure sigma (m)")
    ap.add_argument("--residual", type=float, default=None, help="stage-4 leg residual weight")
    ap.add_argument("--penetration", type=float, nargs=4, default=None, help="per-stage penetration weights")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    body = load_body_model("free")
    cfg = FitConfig.default(iterations_scale=args.iterations_scale, sdf_resolution=args.sdf_resolution)
    for name in ("latent_prior_scale", "interaction_scale", "sigma"):
        if getattr(args, name) is not None:
            setattr(cfg, name, getattr(args, name))
    if args.residual is not None:
        cfg.stages[-1].residual = args.residual
    if args.penetration is not None:
        for stage, weight in zip(cfg.stages, args.penetration, strict=True):
            stage.penetration = weight
    for variant in args.motion_prior:
        print(f"--- motion prior: {variant}")
        run_variant(args, body, cfg, variant)


def run_variant(args, body, cfg, variant: str) -> None:
    rows = []
    for name in args.clips:
        m = load_deepmimic(name, fps=30.0).slice(0, args.frames)
        m = synthetic.place_on_ground(m, body)
        obs = synthetic.observe(m, body, noise_px=args.noise, dropout=args.dropout, seed=0)
        t = time.perf_counter()
        res = fit(
            obs,
            obs.camera,
            body,
            scene=None if args.no_scene else plane_mesh(0.0),
            config=cfg,
            progress=False,
            motion_prior=variant,
        )
        dt = time.perf_counter() - t
        ji = synthetic.pose(res.init, body).joints.numpy()
        out = synthetic.pose(res.motion, body)
        jf = out.joints.numpy()
        sole = foot_points(body, out, torch.as_tensor(res.motion.shape), cfg).numpy()
        gt = obs.joints
        row = (mpjpe(ji, gt), pa_mpjpe(ji, gt), mpjpe(jf, gt), pa_mpjpe(jf, gt), foot_height_error(jf, gt),
               ground_penetration(sole), max(0.0, -1000.0 * float(sole[..., 2].min())))  # fmt: skip
        rows.append(row)
        print(
            f"{name:>10s} T={m.num_frames}: init MPJPE {row[0]:6.1f} PA {row[1]:6.1f} | "
            f"fit MPJPE {row[2]:6.1f} PA {row[3]:6.1f} e_fz {row[4]:5.1f} pen {row[5]:5.1f} "
            f"max {row[6]:5.1f} mm ({dt:.1f} s)"
        )
    mean = np.mean(rows, axis=0)
    print(
        f"{'mean':>10s}: init MPJPE {mean[0]:6.1f} PA {mean[1]:6.1f} | fit MPJPE {mean[2]:6.1f} "
        f"PA {mean[3]:6.1f} e_fz {mean[4]:5.1f} pen {mean[5]:5.1f} max {mean[6]:5.1f} mm"
    )


if __name__ == "__main__":
    main()
