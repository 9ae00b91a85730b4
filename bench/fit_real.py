"""The kinematic fit on a held-apart real capture seen by virtual cameras: pose-space prior and motion models.

    python bench/fit_real.py [--data out/real_motion] [--source assimp_01_01] [--start 0] [--frames 300]
        [--azimuths 0 90 180 270] [--distance 4.5] [--noise 3] [--dropout 0.05]
        [--motion-prior none default OLD.pt ...] [--iterations-scale 1] [--threads 1]

The source is a FreeBody motion file written by ``scripts/fetch_real_motion.py`` (nothing is fetched
here): by default the CMU subject-01 capture ``assimp_01_01`` (10 s of forward jumps and turns on flat
ground). Both CMU captures of that subject (``01_01``, ``01_03``; ``motion_prior.HELD_OUT_REAL``) are
held apart from the training of the shipped motion model (``scripts/train_motion_prior.sh``), so this
is a source it never saw. The motion is put on the ground and seen, for each azimuth, by a virtual
1920x1080 camera ``--distance`` metres from its mean pelvis, 1.2 m high
(``mocon.kinematic.synthetic.orbit_camera``), with Gaussian pixel noise and random drop-outs (seed =
the azimuth's index), then fitted with the shipped 4-stage configuration and a ground plane
(``config/fit.yaml``), once per ``--motion-prior`` variant: ``none`` (pose-space prior
``||theta||^2``), ``default`` (the shipped weights) or a weights file (the weights shipped before the
real captures: ``git show 80dc328:src/mocon/kinematic/data/motion_prior.pt > old.pt``).

Per variant and azimuth, and the mean over the azimuths (mm): MPJPE (root-relative), PA-MPJPE (per-frame
similarity Procrustes), e_S (mm/frame, difference of joint speeds), e_fz (foot-joint height error),
pen (the deepest point below the ground over all frames: joints, sole points and the foot boxes' bottom
corners, :func:`mocon.kinematic.fit.penetration_points`), skate (foot skating: % of the
foot-contact frame pairs sliding faster than eval.yaml's foot_slide_speed; the source's own in the
header) and the fit's seconds; for a motion model also the PA-MPJPE of the source's own poses encoded
and decoded (what it can represent). The last line holds the means as ``name=value`` pairs, the
variant first (a weights file by its stem): ``none_pa_mpjpe=... default_pa_mpjpe=...``. The default
run (2 variants x 4 azimuths x 300 frames) takes a few minutes on one core; ``--frames``,
``--azimuths`` and ``--iterations-scale`` make it longer or shorter.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace as dc_replace
from pathlib import Path

import numpy as np
import torch

from mocon.body import load_body_model
from mocon.eval import metrics
from mocon.kinematic import synthetic
from mocon.kinematic.fit import FitConfig, fit, penetration_points, resolve_motion_prior
from mocon.kinematic.motion_prior import HELD_OUT_REAL
from mocon.kinematic.scene import plane_mesh
from mocon.motion import Motion

METRICS = ("mpjpe", "pa_mpjpe", "e_s", "e_fz", "pen", "skate")


def load_source(data: Path, source: str, start: int, frames: int) -> Motion:
    """The held-apart motion ``data/source.npz`` cut to ``frames`` frames from ``start``."""
    path = data / f"{source}.npz"
    if not path.is_file():
        raise SystemExit(
            f"fit_real: {path}: no such motion file; write it with "
            f"`python scripts/fetch_real_motion.py -o {data}`"
        )
    m = Motion.load(path)
    if start >= m.num_frames:
        raise SystemExit(f"fit_real: --start {start} is past the end of {path} ({m.num_frames} frames)")
    return m.slice(start, min(m.num_frames, start + frames))


def fit_view(args, body, cfg: FitConfig, motion: Motion, azimuth: float, seed: int, variant: str):
    """The metrics row (and seconds) of one fit of ``motion`` seen from ``azimuth``."""
    joints = synthetic.pose(motion, body).joints.numpy()
    cam = synthetic.orbit_camera(
        joints, distance=args.distance, azimuth_deg=azimuth, width=1920, height_px=1080
    )
    obs = synthetic.observe(motion, body, cam, noise_px=args.noise, dropout=args.dropout, seed=seed)
    t = time.perf_counter()
    res = fit(obs, cam, body, scene=plane_mesh(0.0), config=cfg, progress=False, motion_prior=variant)
    seconds = time.perf_counter() - t
    out = synthetic.pose(res.motion, body)
    pred, gt = out.joints.numpy(), obs.joints
    points = penetration_points(body, out, torch.as_tensor(res.motion.shape), cfg).numpy()
    row = {
        "mpjpe": metrics.mpjpe(pred, gt),
        "pa_mpjpe": metrics.pa_mpjpe(pred, gt),
        "e_s": metrics.smoothness_error(pred, gt)[0],
        "e_fz": metrics.foot_height_error(pred, gt),
        "pen": max(0.0, -1000.0 * float(points[..., 2].min())),
        "skate": 100.0 * metrics.foot_skating(pred, motion.fps),
    }
    return row, seconds


def reconstruction_pa_mpjpe(body, motion: Motion, variant: str) -> float | None:
    """PA-MPJPE (mm) of ``motion`` with its body poses encoded and decoded by the variant's motion model
    (root, translation and shape kept): what the model can represent of the source at best; None for
    ``none``."""
    prior = resolve_motion_prior(variant)
    if prior is None:
        return None
    with torch.no_grad():
        body_poses = prior.decode_poses(prior.encode_poses(torch.as_tensor(motion.poses[:, 1:]))).numpy()
    poses = motion.poses.copy()
    poses[:, 1:] = body_poses
    rec = synthetic.pose(dc_replace(motion, poses=poses), body).joints.numpy()
    return metrics.pa_mpjpe(rec, synthetic.pose(motion, body).joints.numpy())


def variant_name(variant: str) -> str:
    return variant if variant in ("none", "default") else Path(variant).stem


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path("out/real_motion"), help="fetch_real_motion.py's -o")
    ap.add_argument("--source", default=HELD_OUT_REAL[0], help="motion file stem in --data (held apart)")
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--azimuths", type=float, nargs="+", default=[0.0, 90.0, 180.0, 270.0])
    ap.add_argument("--distance", type=float, default=4.5, help="camera to mean pelvis, horizontally (m)")
    ap.add_argument("--noise", type=float, default=3.0, help="pixel noise std")
    ap.add_argument("--dropout", type=float, default=0.05)
    ap.add_argument("--motion-prior", nargs="+", default=["none", "default"], help="variants to compare")
    ap.add_argument("--latent-prior-scale", type=float, default=None, help="override config's value")
    ap.add_argument("--iterations-scale", type=float, default=1.0)
    ap.add_argument("--sdf-resolution", type=int, default=128)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    body = load_body_model("free")
    cfg = FitConfig.default(iterations_scale=args.iterations_scale, sdf_resolution=args.sdf_resolution)
    if args.latent_prior_scale is not None:
        cfg.latent_prior_scale = args.latent_prior_scale
    motion = synthetic.place_on_ground(load_source(args.data, args.source, args.start, args.frames), body)
    source_skate = metrics.foot_skating(synthetic.pose(motion, body).joints.numpy(), motion.fps)
    print(
        f"fit_real: {args.source} frames {args.start}-{args.start + motion.num_frames}, "
        f"1920x1080 camera {args.distance} m away, 1.2 m high, azimuths {args.azimuths} deg, "
        f"{args.noise} px noise, {args.dropout:.0%} drop-outs, ground plane, "
        f"iterations x{args.iterations_scale}, latent_prior_scale {cfg.latent_prior_scale}, "
        f"the source's foot skating {100.0 * source_skate:.1f}%"
    )
    print(f"{'variant':>12s} {'azimuth':>7s} " + " ".join(f"{k:>8s}" for k in METRICS) + "      s")
    summary: dict[str, float] = {}
    for variant in args.motion_prior:
        name = variant_name(variant)
        rows = []
        for i, az in enumerate(args.azimuths):
            row, seconds = fit_view(args, body, cfg, motion, az, i, variant)
            rows.append(row)
            cells = " ".join(f"{row[k]:8.1f}" for k in METRICS)
            print(f"{name:>12s} {az:7.0f} {cells} {seconds:6.1f}")
        mean = {k: float(np.mean([r[k] for r in rows])) for k in METRICS}
        print(f"{name:>12s} {'mean':>7s} " + " ".join(f"{mean[k]:8.1f}" for k in METRICS))
        rec = reconstruction_pa_mpjpe(body, motion, variant)
        if rec is not None:
            print(f"{name:>12s} the source's poses encoded and decoded: PA-MPJPE {rec:.1f} mm")
            mean["recon_pa_mpjpe"] = rec
        summary.update({f"{name}_{k}": v for k, v in mean.items()})
    print(" ".join(f"{k}={v:.1f}" for k, v in summary.items()))


if __name__ == "__main__":
    main()
