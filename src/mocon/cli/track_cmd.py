"""``mocon track REFERENCE``: track a reference motion with the simulated character (sampling control).

Writes ``OUT/motion.npz`` (the physical motion), ``OUT/diagnostics.npz`` and ``.csv`` (per frame: each
loss term, the loss, the beam's best loss, foot contacts) and ``OUT/summary.json`` (success per trial,
success rate). Resumable: the beam of the running trial is checkpointed atomically every few frames
(``config/control.yaml`` ``checkpoint_every``) under ``OUT/checkpoint/``, finished trials too; a rerun
with the same arguments continues where the last one stopped.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from mocon import config
from mocon.cli.app import app
from mocon.errors import MoconError
from mocon.fileio import atomic_path
from mocon.motion import Motion


def _load_reference(ref: str) -> Motion:
    p = Path(ref)
    if p.is_file() or p.suffix == ".npz":
        return Motion.load(p)
    from mocon.formats.deepmimic import is_clip, load_deepmimic

    if is_clip(ref):
        return load_deepmimic(ref, fps=30.0)
    raise MoconError(f"{ref}: no such file (a motion .npz or a DeepMimic clip name)")


def _save_trial(result, path: Path) -> None:
    arrays = {f"diag_{k}": v for k, v in result.diagnostics.items()}
    arrays.update(
        states=result.states,
        success=np.array(result.success),
        frames_done=np.array(result.frames_done),
        restarts=np.array(result.restarts),
        seed=np.array(result.seed),
    )
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)


def _load_trial(path: Path):
    from mocon.control.tracker import TrialResult

    with np.load(path, allow_pickle=False) as z:
        d = {k: z[k] for k in z.files}
    diag = {k.removeprefix("diag_"): v for k, v in d.items() if k.startswith("diag_")}
    return TrialResult(
        bool(d["success"]), int(d["frames_done"]), int(d["restarts"]), d["states"], diag, int(d["seed"])
    )


@app.command()
def track(
    reference: Annotated[str, typer.Argument(help="Reference motion .npz (or a DeepMimic clip name).")],
    out: Annotated[Path, typer.Option("-o", "--out", help="Output folder.")],
    keypoints: Annotated[
        Path | None, typer.Option("--keypoints", help="2D keypoints npz (T, 17, 3), one per reference frame.")
    ] = None,
    camera: Annotated[
        Path | None, typer.Option("--camera", help="Camera JSON (K, R, t, width, height).")
    ] = None,
    sampler: Annotated[
        str, typer.Option("--sampler", help="uniform | gaussian | cmaes | prior | none (pure PD).")
    ] = ("uniform"),
    n: Annotated[int | None, typer.Option("-n", help="Samples per frame (N, default 1000).")] = None,
    k: Annotated[int | None, typer.Option("-k", help="Saved states (K, default 20).")] = None,
    trials: Annotated[int, typer.Option("--trials", help="Independent trials (success rate).")] = 1,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the first trial.")] = 0,
    threads: Annotated[int, typer.Option("--threads", help="Simulation threads.")] = 2,
    prior: Annotated[
        Path | None, typer.Option("--prior", help="Prior weights for --sampler prior (default: shipped).")
    ] = None,
    smpl_path: Annotated[
        str | None, typer.Option("--smpl-path", help="SMPL model files (body model smpl).")
    ] = None,
) -> None:
    """Track REFERENCE with sampling-based control; write the physical motion and diagnostics to OUT."""
    from tqdm import tqdm

    from mocon.body import load_body_model
    from mocon.control.dynamics import MujocoDynamics
    from mocon.control.samplers import make_sampler
    from mocon.control.tracker import Keypoints2D, Tracker, TrackSettings, TrialState, save_diagnostics
    from mocon.kinematic.camera import Camera

    if trials < 1:
        raise MoconError(f"--trials must be >= 1, got {trials}")
    if (keypoints is None) != (camera is None):
        raise MoconError("--keypoints and --camera go together (the reprojection term needs both)")
    motion = _load_reference(reference)
    kp = Keypoints2D.load(keypoints) if keypoints is not None else None
    cam = Camera.load(camera) if camera is not None else None
    settings = TrackSettings.from_config(num_samples=n, num_saved=k)
    if sampler == "none":
        settings.num_samples = settings.num_saved = 1
        settings.max_restarts = 0
    if sampler == "prior":
        from mocon.prior.sampler import PriorSampler

        smp = PriorSampler(prior)
    else:
        smp = make_sampler(sampler)
    body = load_body_model(motion.body_model if motion.body_model in ("free", "smpl") else "free", smpl_path)
    shape = motion.shape if motion.shape.size == body.num_betas else None

    ckpt = out / "checkpoint"
    meta = {
        "reference": str(Path(reference).resolve()) if Path(reference).is_file() else reference,
        "keypoints": None if keypoints is None else str(keypoints.resolve()),
        "sampler": sampler,
        "n": settings.num_samples,
        "k": settings.num_saved,
        "trials": trials,
        "seed": seed,
    }
    meta_path = ckpt / "meta.json"
    if meta_path.is_file():
        old = json.loads(meta_path.read_text())
        if old != meta:
            raise MoconError(
                f"{out}: holds a checkpoint of another run ({old}); use another -o or delete {ckpt}"
            )
    else:
        with atomic_path(meta_path) as tmp:
            tmp.write_text(json.dumps(meta, indent=2))

    dyn = MujocoDynamics.create(body, shape, nthread=threads, keypoints=kp is not None)
    every = max(1, int(config.load("control")["checkpoint_every"]))
    try:
        tracker = Tracker(dyn, smp, settings, camera=cam)
        tracker._setup(motion, kp)
        total = tracker.num_frames
        results = []
        t0 = time.time()
        for i in range(trials):
            done_path = ckpt / f"trial_{i}.npz"
            if done_path.is_file():
                results.append(_load_trial(done_path))
                continue
            state_path = ckpt / "current.npz"
            resume = TrialState.load(state_path) if state_path.is_file() else None
            if resume is not None and resume.seed != seed + i:
                resume = None
            bar = tqdm(total=total, desc=f"track {sampler} trial {i + 1}/{trials}", unit="frame")
            bar.update(len(resume.beams) if resume else 1)

            def progress(t: int, _total: int, bar=bar) -> None:
                bar.n = t
                bar.refresh()

            def checkpoint(st: TrialState, path=state_path) -> None:
                if len(st.beams) % every == 0:
                    st.save(path)

            res = tracker.run_trial(seed + i, progress=progress, checkpoint=checkpoint, resume=resume)
            bar.close()
            _save_trial(res, done_path)
            state_path.unlink(missing_ok=True)
            results.append(res)
        result = tracker.finish(results)
        result.motion.save(out / "motion.npz")
        save_diagnostics(result.best, out)
        summary = {
            "reference": meta["reference"],
            "sampler": sampler,
            "num_samples": settings.num_samples,
            "num_saved": settings.num_saved,
            "frames": total,
            "success": [r.success for r in results],
            "frames_done": [r.frames_done for r in results],
            "restarts": [r.restarts for r in results],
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
