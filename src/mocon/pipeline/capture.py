"""``mocon capture``: from a video, 2D keypoints or another estimator's motion to a physical motion.

Stages, each writing its result into the output folder so that a rerun skips what is finished:

1. reference (``reference.npz``): a video is run through the detector (``keypoints.json``) and, like a
   keypoint file, fitted by the 4-stage kinematic fit (:mod:`mocon.kinematic.fit`); a kinematic motion
   (our npz, WHAM's ``wham_output.pkl``, GVHMR's ``hmr4d_results.pt``) is taken as it is and set on the
   ground (:func:`mocon.kinematic.synthetic.place_on_ground`). SMPL betas cannot be carried onto the
   free body model, so an SMPL motion without SMPL model files is posed with FreeBody's mean shape;
2. character for the reference's shape and tracking with the sampler (default: ``default_sampler``),
   resumable in ``checkpoint/`` (:mod:`mocon.pipeline.tracking`). A trial that runs out of restarts goes
   on from the reference's state at the frame it failed, at most ``capture_max_resets`` times
   (``control.yaml``; ``metrics.json``'s ``resets`` lists the frames, and such a trial is not a success),
   so that a long video gets a physical motion to its end;
3. exports: ``physical.npz`` (SMPL layout), ``physical.bvh``, ``diagnostics.npz``/``.csv``,
   ``metrics.json``, ``video.mp4`` (reference and physical side by side; over the video frames for video
   input) and ``report.html``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from mocon import config as mconfig
from mocon.body import load_body_model
from mocon.body.model import BodyModel
from mocon.errors import MoconError
from mocon.fileio import atomic_path
from mocon.formats.keypoints import KeypointTrack, read_keypoints, write_kp_json
from mocon.kinematic.camera import Camera
from mocon.motion import Motion

VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v")
MOTION_SUFFIXES = (".npz", ".pkl", ".pt")
KEYPOINT_SUFFIXES = (".json", ".npy")  # and OpenPose folders (mocon.formats.keypoints.read_keypoints)


@dataclass
class CaptureOptions:
    """Everything ``mocon capture`` can be told; defaults are the paper's (``config/*.yaml``)."""

    sampler: str | None = None  # None: control.yaml's default_sampler
    prior: Path | None = None  # prior weights (default: the shipped ones)
    num_samples: int | None = None  # N (config default 1000)
    num_saved: int | None = None  # K (config default 20)
    trials: int = 1
    seed: int = 0
    threads: int = 2
    sim: str = "mujoco"  # simulator backend: mujoco | pybullet
    camera: Path | None = None
    fps: float | None = None  # frame rate of inputs that carry none (video, WHAM, GVHMR)
    max_frames: int | None = None
    smpl_path: str | None = None
    fit_iterations_scale: float = 1.0
    motion_prior: str | None = None  # the fit's motion prior: None (config), 'none', or a weights file
    render: bool = True
    progress: bool = True
    verbose: bool = False  # let the detector's own (MediaPipe) log lines through to stderr
    max_resets: int | None = None  # None: control.yaml's capture_max_resets (0: a failed trial stops)


@dataclass
class CaptureResult:
    reference: Motion
    physical: Motion
    success_rate: float
    metrics: dict[str, dict[str, float]]
    out_dir: Path
    files: dict[str, Path]
    resets: list[int] = field(default_factory=list)  # frames the best trial went on from the reference


def _read_motion(path: Path, fps: float) -> Motion:
    from mocon.formats.estimators import read_gvhmr, read_wham

    if path.suffix == ".pkl":
        return read_wham(path, fps=fps)
    if path.suffix == ".pt":
        return read_gvhmr(path, fps=fps)
    return Motion.load(path)


def _body_for(motion: Motion, opts: CaptureOptions) -> tuple[BodyModel, Motion]:
    """The body model a reference is posed with, and the reference expressed in it."""
    if motion.body_model == "smpl" and opts.smpl_path is not None:
        return load_body_model("smpl", opts.smpl_path, gender=motion.gender), motion
    body = load_body_model("free")
    if motion.body_model != "free" or motion.shape.size != body.num_betas:
        motion = replace(motion, shape=np.zeros(body.num_betas), body_model="free")
    return body, motion


def _camera_for(opts: CaptureOptions, track: KeypointTrack, out: Path) -> tuple[Camera, KeypointTrack]:
    """The camera, and the track undistorted for it (a camera file with lens distortion); without a
    camera file the one estimated from the keypoints, written to ``out`` (``camera_estimated.json``)."""
    if opts.camera is not None:
        from mocon.kinematic.camera_files import camera_for_track

        return camera_for_track(opts.camera, track)
    from mocon.kinematic.camera_estimate import camera_from_detections

    return camera_from_detections(track, load_body_model("free"), out), track


def _fit_reference(track: KeypointTrack, camera: Camera, body: BodyModel, opts: CaptureOptions) -> Motion:
    from mocon.kinematic.fit import FitConfig, fit
    from mocon.kinematic.scene import plane_mesh

    overrides: dict[str, Any] = {}
    if opts.motion_prior is not None:
        overrides["motion_prior"] = opts.motion_prior
    cfg = FitConfig.default(iterations_scale=opts.fit_iterations_scale, **overrides)
    res = fit(track.keypoints, camera, body, fps=track.fps, scene=plane_mesh(0.0), config=cfg,
              progress=opts.progress)  # fmt: skip
    res.motion.source = track.source
    return res.motion


def _seen_part(track: KeypointTrack) -> tuple[KeypointTrack, int]:
    """The stretch of ``track`` in which the person is seen (:meth:`KeypointTrack.seen_span` with the
    fit's ``data`` settings) and its first frame; says so when frames are left out."""
    import sys

    from mocon.kinematic.fit import FitConfig

    cfg = FitConfig.default()
    start, stop = track.seen_span(cfg.max_unseen_gap, cfg.min_seen_keypoints, cfg.min_confidence)
    if stop == 0:
        raise MoconError(f"{track.source}: no frame has {cfg.min_seen_keypoints} keypoints: no person to fit")
    if (start, stop) != (0, track.num_frames):
        seen = f"frames {start}-{stop - 1} of {track.num_frames}"
        gaps = f"gaps of at most {cfg.max_unseen_gap:g} s bridged"
        print(f"{track.source}: the person is seen in {seen} ({gaps}): capturing those", file=sys.stderr)
    return track.slice(start, stop), start


def make_reference(
    source: Path, out: Path, opts: CaptureOptions
) -> tuple[Motion, KeypointTrack | None, Camera | None, Path | None, int]:
    """Stage 1: (reference motion, keypoint track or None, camera or None, video path or None, the
    first input frame captured: keypoint input is cut to the stretch in which the person is seen)."""
    ref_path, kp_path = out / "reference.npz", out / "keypoints.json"
    video = source if source.suffix.lower() in VIDEO_SUFFIXES else None
    is_motion = source.suffix.lower() in MOTION_SUFFIXES and not kp_path.is_file()
    if not source.exists():
        raise MoconError(f"{source}: no such file or folder")
    if is_motion:
        motion = Motion.load(ref_path) if ref_path.is_file() else _read_motion(source, opts.fps or 30.0)
        if opts.max_frames:
            motion = motion.slice(0, opts.max_frames)
        if not ref_path.is_file():
            from mocon.kinematic.synthetic import place_on_ground

            body, motion = _body_for(motion, opts)
            motion = place_on_ground(motion, body)
            motion.save(ref_path)
        return motion, None, None, None, 0
    if video is not None:
        if kp_path.is_file():
            track = read_keypoints(kp_path)
        else:
            from mocon.kinematic.detect import detect

            track = detect(video, max_frames=opts.max_frames, progress=opts.progress, verbose=opts.verbose)
            write_kp_json(kp_path, track)
    else:
        track = read_keypoints(source, fps=opts.fps)
        if opts.max_frames:
            track = track.slice(0, opts.max_frames)
    track, start = _seen_part(track)
    camera, track = _camera_for(opts, track, out)
    if ref_path.is_file():
        motion = Motion.load(ref_path)
    else:
        motion = _fit_reference(track, camera, load_body_model("free"), opts)
        motion.save(ref_path)
    return motion, track, camera, video, start


def _sampler(opts: CaptureOptions, fitted: bool):
    from mocon.prior.sampler import sampler_named

    return sampler_named(opts.sampler, opts.prior, fitted=fitted)


def joints_of(motion: Motion, body: BodyModel) -> np.ndarray:
    """(T, 24, 3) joint positions of a motion posed with ``body``."""
    from mocon.kinematic.synthetic import pose

    return pose(motion, body).joints.numpy()


def capture(
    source: str | Path,
    out_dir: str | Path,
    opts: CaptureOptions | None = None,
    ground_truth: Motion | None = None,
) -> CaptureResult:
    """Run the whole capture of ``source`` into ``out_dir`` (resumable; see the module docstring)."""
    from mocon.control.dynamics import SimDynamics
    from mocon.control.samplers import default_sampler
    from mocon.control.tracker import Keypoints2D, Tracker, TrackSettings, save_diagnostics
    from mocon.formats.bvh import write_bvh
    from mocon.pipeline.tracking import run_tracking
    from mocon.viz.report import metrics_row

    opts = replace(opts or CaptureOptions())
    src, out = Path(source), Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    reference, track, camera, video, start = make_reference(src, out, opts)
    if opts.sampler is None:  # a reference fitted to keypoints has its own default
        opts.sampler = default_sampler(fitted=track is not None)
    body, reference = _body_for(reference, opts)

    kp = None
    if track is not None and camera is not None:
        n = min(reference.num_frames, track.num_frames)
        reference = reference.slice(0, n)
        kp = Keypoints2D(track.keypoints[:n, :, :2], track.keypoints[:n, :, 2])
    # a reference fitted from 2D keypoints jitters: it is low-passed before tracking, and tracked with
    # control.yaml's `fitted` settings
    resets = mconfig.load("control")["capture_max_resets"] if opts.max_resets is None else opts.max_resets
    settings = TrackSettings.from_config(fitted=track is not None, num_samples=opts.num_samples,
                                         num_saved=opts.num_saved, max_resets=int(resets))  # fmt: skip
    meta = {"source": str(src.resolve()), "sampler": opts.sampler, "n": settings.num_samples,
            "k": settings.num_saved, "trials": opts.trials, "seed": opts.seed,
            "prior": None if opts.prior is None else str(opts.prior), "sim": opts.sim}  # fmt: skip
    dyn = SimDynamics.create(body, reference.shape, nthread=opts.threads, keypoints=kp is not None,
                                sim=opts.sim)  # fmt: skip
    try:
        tracker = Tracker(dyn, _sampler(opts, fitted=track is not None), settings, camera=camera)
        result = run_tracking(tracker, reference, kp, out / "checkpoint", meta, opts.trials, opts.seed,
                              progress=opts.progress)  # fmt: skip
    finally:
        dyn.close()
    physical = result.motion
    # the kinematic reference at the sampling rate, set on the ground like the tracker set it (as
    # fitted: the tracker's smoothing of it is part of the physics stage)
    lift = tracker.ground_shift[:, None] * np.array([0.0, 0.0, 1.0])
    reference30 = replace(tracker.ref_input, trans=tracker.ref_input.trans + lift)
    files = {"reference": out / "reference.npz", "physical": out / "physical.npz",
             "bvh": out / "physical.bvh", "metrics": out / "metrics.json"}  # fmt: skip
    physical.save(files["physical"])
    rest = body.rest_joints(body.zero_shape().new_tensor(physical.shape)).detach().numpy()
    write_bvh(files["bvh"], physical, rest)
    save_diagnostics(result.best, out)

    gt_joints = None
    if ground_truth is not None:
        gt_body, gt = _body_for(ground_truth.resample(reference30.fps), opts)
        gt_joints = joints_of(gt, gt_body)
    def row(joints: np.ndarray, fps: float) -> dict[str, float]:
        """Metrics over the frames the motion has (a fallen trial stops early), against the truth."""
        if gt_joints is None:
            return metrics_row(joints, fps)
        n = min(len(joints), len(gt_joints))
        return metrics_row(joints[:n], fps, gt_joints[:n])

    # the fit as written (reference.npz, at the sampling rate) and as the tracker stands it on the
    # character's feet (lifted by the stance grounding, a translation: the same joints moved up)
    fitted = joints_of(tracker.ref_input, body)
    rows = {
        "kinematic reference, as fitted": row(fitted, reference30.fps),
        "kinematic reference": row(fitted + lift[:, None], reference30.fps),
        "physical (ours)": row(joints_of(physical, body), physical.fps),
    }
    if gt_joints is not None:
        rows["ground truth"] = row(gt_joints, reference30.fps)
    summary = {"success_rate": result.success_rate, "frames": physical.num_frames,
               "frames_reference": reference30.num_frames, "resets": result.best.resets,
               "sampler": opts.sampler, "rows": rows}  # fmt: skip
    with atomic_path(files["metrics"]) as tmp:
        tmp.write_text(json.dumps(summary, indent=2) + "\n")

    if opts.render:
        files |= render_outputs(out, body, reference30, physical, video, camera, rows, summary, opts,
                                video_start=start)  # fmt: skip
    return CaptureResult(reference30, physical, result.success_rate, rows, out, files, result.best.resets)


def render_outputs(
    out: Path, body: BodyModel, reference: Motion, physical: Motion, video: Path | None,
    camera: Camera | None, rows: dict[str, dict[str, float]], summary: dict[str, Any], opts: CaptureOptions,
    video_start: int = 0,
) -> dict[str, Path]:
    """Stage 3's pictures: ``video.mp4`` and ``report.html`` with its plots; the motions start at
    ``video``'s frame ``video_start``."""
    from mocon.character import build_character
    from mocon.viz.plots import standard_plots
    from mocon.viz.render import render_side_by_side
    from mocon.viz.report import write_report

    character = build_character(body, physical.shape)
    video_path = out / "video.mp4"
    frames: Any = video
    video_fps = None  # the file's
    if video is not None and video_start > 0:
        from itertools import islice

        from mocon.viz.render import read_video, video_info

        frames, video_fps = islice(read_video(video), video_start, None), video_info(video).fps or None
    render_side_by_side(character, reference, physical, video_path, video_frames=frames,
                        camera=camera if video is not None else None, progress=opts.progress,
                        video_fps=video_fps, resets=summary["resets"])  # fmt: skip
    rest = body.rest_joints(body.zero_shape().new_tensor(physical.shape)).detach().numpy()
    plots = standard_plots({"reference": reference, "physical": physical}, rest)
    info = {k: v for k, v in summary.items() if k != "rows"}
    report = write_report(out, rows, plots, video_path.name, info=info)
    return {"video": video_path, "report": Path(report)}
