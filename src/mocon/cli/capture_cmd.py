"""``mocon capture INPUT... -o OUT`` and ``mocon demo``: the main job (see :mod:`mocon.pipeline.capture`;
many inputs: :mod:`mocon.pipeline.batch`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from mocon.cli.app import CAMERA_HELP, Quiet, app
from mocon.cli.fit_cmd import MotionPrior, checked_motion_prior
from mocon.cli.where import Ray, Workers, where
from mocon.errors import MoconError
from mocon.pipeline.batch import BatchResult
from mocon.pipeline.capture import CaptureOptions, CaptureResult

Sampler = Annotated[str | None, typer.Option(
    help="prior | cmaes | gaussian | uniform | none (pure PD); default: control.yaml's "
         "fitted.default_sampler for a reference fitted to keypoints, else default_sampler.")]
Prior = Annotated[Path | None, typer.Option(help="Prior weights (default: the shipped ones).")]
N = Annotated[int | None, typer.Option("-n", help="Samples per frame N (default 1000).")]
K = Annotated[int | None, typer.Option("-k", help="Saved states K (default 20).")]
Trials = Annotated[int, typer.Option(help="Independent tracking trials.")]
Seed = Annotated[int, typer.Option(help="Seed of the first trial.")]
Threads = Annotated[int, typer.Option(help="Simulation threads (PyBullet: worker processes).")]
Sim = Annotated[str, typer.Option(help="Simulator: mujoco | pybullet (the paper's).")]
NoRender = Annotated[bool, typer.Option("--no-render", help="Skip the video and the report.")]
DEMO_OUT = Path("out/demo")
Verbose = Annotated[bool, typer.Option("--verbose", help="Show the detector's (MediaPipe's) log lines.")]


def _report(res: CaptureResult) -> None:
    phys = res.metrics["physical (ours)"]
    shown = " ".join(f"{k}={v:.3g}" for k, v in phys.items())
    resets = f" resets={len(res.resets)} (frames {', '.join(map(str, res.resets))})" if res.resets else ""
    typer.echo(f"{res.out_dir}: frames={res.physical.num_frames} success_rate={res.success_rate:.2f}{resets} "
               f"{shown}")  # fmt: skip
    for name, path in res.files.items():
        typer.echo(f"  {name}: {path}")


def _report_batch(res: BatchResult) -> None:
    for r in res.rows:
        done = r["status"] == "done"
        shown = f"frames={r['frames']} success_rate={r['success']:.2f}" if done else r["error"]
        typer.echo(f"{r['name']}: {r['status']} {shown}")
    files = f"{res.files['summary']}, {res.files['index']}"
    typer.echo(f"{len(res.rows)} inputs ({res.computed} run now): {files}")
    if res.failed:
        raise MoconError(f"{len(res.failed)} of {len(res.rows)} inputs failed; see {res.files['summary']}")


@app.command()
def capture(
    sources: Annotated[list[Path], typer.Argument(
        help="Video, keypoint file (kp.json/AlphaPose/OpenPose/COCO), motion npz, wham_output.pkl or "
             "hmr4d_results.pt; several of them, a folder of them or a .txt list of paths: OUT/<name>/ each."
    )],
    out: Annotated[Path, typer.Option("-o", "--out", help="Output folder (a rerun resumes).")],
    camera: Annotated[Path | None, typer.Option(help=CAMERA_HELP)] = None,
    fps: Annotated[float | None, typer.Option(help="Frame rate of inputs that carry none.")] = None,
    max_frames: Annotated[int | None, typer.Option(help="Use only the first frames.")] = None,
    smpl_path: Annotated[str | None, typer.Option(help="SMPL model files for SMPL motions.")] = None,
    motion_prior: MotionPrior = None,
    sampler: Sampler = None, prior: Prior = None, n: N = None, k: K = None, trials: Trials = 1,
    seed: Seed = 0, threads: Threads = 2, sim: Sim = "mujoco", no_render: NoRender = False,
    quiet: Quiet = False, verbose: Verbose = False, workers: Workers = None, ray: Ray = None,
    max_resets: Annotated[int | None, typer.Option(
        help="Times a trial out of restarts goes on from the reference's state at the frame it failed "
             "(default: control.yaml's capture_max_resets; 0: it stops there)."
    )] = None,
) -> None:  # fmt: skip
    """Capture a physically plausible motion from each SOURCE into OUT (many: OUT/<name>/ each)."""
    from mocon.pipeline.batch import capture_batch, is_batch
    from mocon.pipeline.capture import capture as run

    fit_prior = None if motion_prior is None else checked_motion_prior(motion_prior)
    opts = CaptureOptions(sampler=sampler, prior=prior, num_samples=n, num_saved=k, trials=trials, seed=seed,
                          threads=threads, sim=sim, camera=camera, fps=fps, max_frames=max_frames,
                          smpl_path=smpl_path, motion_prior=fit_prior, render=not no_render,
                          progress=not quiet, verbose=verbose, max_resets=max_resets)  # fmt: skip
    if is_batch(sources):
        _report_batch(capture_batch(sources, out, opts, where(workers, ray, threads)))
    else:
        _report(run(sources[0], out, opts))


@app.command()
def demo(
    out: Annotated[Path, typer.Option("-o", "--out", help="Output folder (a rerun resumes).")] = DEMO_OUT,
    clip: Annotated[str, typer.Option(help="DeepMimic clip observed by the virtual camera.")] = "walk",
    sampler: Sampler = None, prior: Prior = None, n: N = None, k: K = None, trials: Trials = 2,
    seed: Seed = 0, threads: Threads = 2, no_render: NoRender = False, quiet: Quiet = False,
) -> None:  # fmt: skip
    """The embedded default: a DeepMimic clip seen by a virtual camera, captured end to end.

    The demo tracks with the shipped neural prior, the paper's method (``control.yaml``
    ``fitted.default_sampler``); ``--sampler uniform`` (or gaussian, cmaes) picks a baseline. It runs
    two trials (seeds 0 and 1) and keeps the best successful one (a trial that falls is reported by
    ``success_rate``; at N=1000, K=20 both track this fitted walk to its end).
    """
    from mocon.pipeline.demo import demo as run

    opts = CaptureOptions(sampler=sampler, prior=prior, num_samples=n, num_saved=k, trials=trials, seed=seed,
                          threads=threads, render=not no_render, progress=not quiet)  # fmt: skip
    res = run(out, clip=clip, opts=opts)
    _report(res)
    if "report" in res.files:
        typer.echo(f"open {res.files['report']}")
