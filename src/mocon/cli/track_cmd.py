"""``mocon track REFERENCE``: track a reference motion with the simulated character (sampling control).

Writes ``OUT/motion.npz`` (the physical motion), ``OUT/diagnostics.npz`` and ``.csv`` (per frame: each
loss term, the loss, the beam's best loss, foot contacts) and ``OUT/summary.json`` (success per trial,
success rate). Resumable: the beam of the running trial is checkpointed atomically every few frames
(``config/control.yaml`` ``checkpoint_every``) under ``OUT/checkpoint/``, finished trials too; a rerun
with the same arguments continues where the last one stopped. A reference fitted to 2D keypoints
(``mocon fit``; assumed when ``--keypoints`` is given, ``--fitted/--as-given`` decide) is low-passed by
``smooth_fitted_reference`` before tracking and tracked with ``control.yaml``'s ``fitted`` weights and
sampler settings, as ``mocon capture`` does (a fit jitters).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated

import typer

from mocon.cli.app import CAMERA_HELP, Quiet, app
from mocon.errors import MoconError
from mocon.fileio import atomic_path
from mocon.formats.reference import load_reference


@app.command()
def track(
    reference: Annotated[str, typer.Argument(help="Reference motion .npz (or a DeepMimic clip name).")],
    out: Annotated[Path, typer.Option("-o", "--out", help="Output folder.")],
    keypoints: Annotated[
        Path | None, typer.Option("--keypoints", help="2D keypoints npz (T, 17, 3), one per reference frame.")
    ] = None,
    camera: Annotated[
        Path | None, typer.Option("--camera", help=CAMERA_HELP)
    ] = None,
    sampler: Annotated[
        str | None,
        typer.Option("--sampler", help="uniform | gaussian | cmaes | prior | none (pure PD); default: "
                     "control.yaml's default_sampler."),
    ] = None,
    n: Annotated[int | None, typer.Option("-n", help="Samples per frame (N, default 1000).")] = None,
    k: Annotated[int | None, typer.Option("-k", help="Saved states (K, default 20).")] = None,
    trials: Annotated[int, typer.Option("--trials", help="Independent trials (success rate).")] = 1,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the first trial.")] = 0,
    threads: Annotated[int, typer.Option("--threads", help="Simulation threads.")] = 2,
    sim: Annotated[str, typer.Option("--sim", help="Simulator: mujoco | pybullet (the paper's).")] = "mujoco",
    prior: Annotated[
        Path | None, typer.Option("--prior", help="Prior weights for --sampler prior (default: shipped).")
    ] = None,
    smpl_path: Annotated[
        str | None, typer.Option("--smpl-path", help="SMPL model files (body model smpl).")
    ] = None,
    fitted: Annotated[
        bool | None,
        typer.Option("--fitted/--as-given", help="The reference was fitted to 2D keypoints (mocon fit): "
                     "low-pass it by control.yaml's smooth_fitted_reference and track it with its "
                     "fitted settings, as mocon capture does; "
                     "default: --fitted with --keypoints, else --as-given."),
    ] = None,
    quiet: Quiet = False,
) -> None:
    """Track REFERENCE with sampling-based control; write the physical motion and diagnostics to OUT."""
    from mocon.body import load_body_model
    from mocon.control.dynamics import SimDynamics
    from mocon.control.samplers import default_sampler
    from mocon.control.tracker import Keypoints2D, Tracker, TrackSettings, save_diagnostics
    from mocon.formats.keypoints import read_keypoints
    from mocon.kinematic.camera_files import camera_for_track
    from mocon.pipeline.tracking import run_tracking
    from mocon.prior.sampler import sampler_named

    if trials < 1:
        raise MoconError(f"--trials must be >= 1, got {trials}")
    if (keypoints is None) != (camera is None):
        raise MoconError("--keypoints and --camera go together (the reprojection term needs both)")
    motion = load_reference(reference)
    kp = cam = None
    if keypoints is not None and camera is not None:
        cam, track = camera_for_track(camera, read_keypoints(keypoints))
        kp = Keypoints2D.from_track(track)
    fitted = keypoints is not None if fitted is None else fitted
    sampler = sampler or default_sampler(fitted=fitted)
    settings = TrackSettings.from_config(fitted=fitted, num_samples=n, num_saved=k)
    if sampler == "none":
        settings.num_samples = settings.num_saved = 1
        settings.max_restarts = 0
    smp = sampler_named(sampler, prior, fitted=fitted)
    body = load_body_model(motion.body_model if motion.body_model in ("free", "smpl") else "free", smpl_path)
    shape = motion.shape if motion.shape.size == body.num_betas else None

    meta = {
        "reference": str(Path(reference).resolve()) if Path(reference).is_file() else reference,
        "keypoints": None if keypoints is None else str(keypoints.resolve()),
        "sampler": sampler,
        "n": settings.num_samples,
        "k": settings.num_saved,
        "trials": trials,
        "seed": seed,
        "sim": sim,
        "smooth_reference": settings.smooth_reference,
    }
    dyn = SimDynamics.create(body, shape, nthread=threads, keypoints=kp is not None, sim=sim)
    try:
        t0 = time.time()
        tracker = Tracker(dyn, smp, settings, camera=cam)
        result = run_tracking(tracker, motion, kp, out / "checkpoint", meta, trials=trials, seed=seed,
                              progress=not quiet)  # fmt: skip
        results = result.trials
        total = tracker.num_frames
        result.motion.save(out / "motion.npz")
        save_diagnostics(result.best, out)
        summary = {
            "reference": meta["reference"],
            "sampler": sampler,
            "num_samples": settings.num_samples,
            "num_saved": settings.num_saved,
            "smooth_reference": settings.smooth_reference,
            "frames": total,
            "success": [r.success for r in results],
            "frames_done": [r.frames_done for r in results],
            "restarts": [r.restarts for r in results],
            "passes": [r.passes for r in results],  # 2+: a refinement pass's path was kept
            "success_rate": result.success_rate,
            "best_trial_seed": result.best.seed,
            "mean_loss": result.best.mean_loss,
            "seconds_this_run": round(time.time() - t0, 3),
        }
        with atomic_path(out / "summary.json") as tmp:
            tmp.write_text(json.dumps(summary, indent=2) + "\n")
    finally:
        dyn.close()
    typer.echo(
        f"{out / 'motion.npz'}: frames={result.motion.num_frames} success_rate={result.success_rate:.2f} "
        f"({sum(r.success for r in results)}/{trials}) mean_loss={result.best.mean_loss:.3f}"
    )
