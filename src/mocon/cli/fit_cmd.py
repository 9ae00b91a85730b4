"""``mocon fit KEYPOINTS -o reference.npz``: the 4-stage kinematic fit of a reference motion.

Keypoints: our ``kp.json``, AlphaPose / OpenPose / COCO JSON (via :mod:`mocon.formats.keypoints`), or
an ``.npy`` / ``.npz`` array (T, 17, 3) of x, y, confidence (npz key ``keypoints``, optional ``fps``).
Camera: ``--camera FILE`` (our JSON, an OpenCV calibration, an Anipose / Pose2Sim TOML as
``FILE#NAME``; see :mod:`mocon.kinematic.camera_files`; distorted keypoints are undistorted), else the
camera estimated from the keypoints (:mod:`mocon.kinematic.camera_estimate`: height, pitch, roll, focal
length for the image size, ``--width``/``--height`` or the track's), printed and written as
``camera_estimated.json`` beside the output; when too few frames allow it, the default camera (level,
1 m above the ground, looking along +Y) with a warning.
Scene for the stage-4 interaction term and the penetration term: ``--scene MESH``,
``--stairs HEIGHT,DEPTH,COUNT`` (the simulator's :class:`mocon.sim.terrain.Stairs` with its default
placement, on a floor at ``z = 0``), else the ground plane ``z = --ground`` (``--no-scene`` turns both
terms off).
Pose prior: ``--motion-prior`` ``default`` (the shipped latent motion VAE; the fit optimises its per-frame
latent), a weights file from ``mocon motion-prior-train``, or ``none`` (pose-space prior ``||theta||^2``).
The output is written atomically.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Annotated, Any

import typer

from mocon.cli.app import CAMERA_HELP, Quiet, app
from mocon.errors import MoconError


def _parse_stairs(text: str):
    from mocon.kinematic.scene import Stairs

    try:
        h, d, n = text.split(",")
        return Stairs(height=float(h), depth=float(d), count=int(n))
    except ValueError:
        raise MoconError(f"--stairs wants HEIGHT,DEPTH,COUNT (e.g. 0.15,0.3,4), got {text!r}") from None


MotionPrior = Annotated[str | None, typer.Option(
    help="The fit's motion prior: weights .pt, 'default' (shipped) or 'none' (pose-space prior)."
)]  # fmt: skip


def checked_motion_prior(spec: str) -> str:
    """``--motion-prior``'s value, checked: 'none', 'default' or an existing weights file."""
    if spec.lower() not in ("none", "default") and not Path(spec).is_file():
        raise MoconError(f"--motion-prior {spec}: no such weights file (or 'none', 'default')")
    return spec


@app.command()
def fit(
    keypoints: Annotated[Path, typer.Argument(help="kp.json, AlphaPose/OpenPose/COCO JSON or .npy/.npz")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Reference motion npz to write.")],
    camera: Annotated[Path | None, typer.Option(help=CAMERA_HELP)] = None,
    scene: Annotated[Path | None, typer.Option(help="Scene mesh (any format trimesh reads).")] = None,
    stairs: Annotated[str | None, typer.Option(help="Stairs scene HEIGHT,DEPTH,COUNT (metres).")] = None,
    ground: Annotated[float, typer.Option(help="Ground plane height when no scene is given.")] = 0.0,
    no_scene: Annotated[bool, typer.Option("--no-scene", help="No interaction or penetration term.")] = False,
    fps: Annotated[float | None, typer.Option(help="Frame rate (default: the track's, else 30).")] = None,
    frames: Annotated[int | None, typer.Option(help="Expected number of frames (checked).")] = None,
    width: Annotated[int | None, typer.Option(help="Image width for the default camera.")] = None,
    height: Annotated[int | None, typer.Option(help="Image height for the default camera.")] = None,
    iterations_scale: Annotated[float, typer.Option(help="Multiply every stage's iterations.")] = 1.0,
    sdf_resolution: Annotated[int | None, typer.Option(help="SDF grid points per axis (256).")] = None,
    body_model: Annotated[str, typer.Option(help="Body model id.")] = "free",
    motion_prior: MotionPrior = None,
    quiet: Quiet = False,
) -> None:
    """Fit a reference motion (pose, global rotation/translation, one shape) to 2D keypoints."""
    from mocon.body import load_body_model
    from mocon.formats.keypoints import read_keypoints
    from mocon.kinematic.camera_estimate import camera_from_detections
    from mocon.kinematic.camera_files import camera_for_track
    from mocon.kinematic.fit import FitConfig, check_keypoints
    from mocon.kinematic.fit import fit as run_fit
    from mocon.kinematic.scene import load_mesh, plane_mesh, terrain_mesh

    if sum(x is not None for x in (scene, stairs)) + no_scene > 1:
        raise MoconError("give at most one of --scene, --stairs, --no-scene")
    if iterations_scale <= 0:
        raise MoconError(f"--iterations-scale must be positive, got {iterations_scale}")
    track = read_keypoints(keypoints)
    if camera is not None:
        cam, track = camera_for_track(camera, track)
    kp, kp_fps, size = track.keypoints, track.fps, (track.width, track.height)
    kp = check_keypoints(kp, frames, source=str(keypoints))
    body = load_body_model(body_model)
    if camera is None:
        w, h = (width, height) if width and height else size
        if not (w and h):
            raise MoconError("no camera: give --camera, or --width and --height of the images")
        track = replace(track, keypoints=kp, width=int(w), height=int(h))
        cam = camera_from_detections(track, body, output.parent)
    if no_scene:
        mesh = None
    elif scene is not None:
        mesh = load_mesh(str(scene))
    elif stairs is not None:
        mesh = terrain_mesh(_parse_stairs(stairs))
    else:
        mesh = plane_mesh(ground)
    overrides: dict[str, Any] = {} if sdf_resolution is None else {"sdf_resolution": int(sdf_resolution)}
    if motion_prior is not None:
        overrides["motion_prior"] = checked_motion_prior(motion_prior)
    cfg = FitConfig.default(iterations_scale=iterations_scale, **overrides)
    res = run_fit(
        kp, cam, body, fps=fps or kp_fps, scene=mesh, config=cfg, progress=not quiet, num_frames=frames
    )
    res.motion.source = str(keypoints)
    res.motion.save(output)
    final = res.history[-1] if res.history else {}
    typer.echo(
        f"{output}: frames={res.motion.num_frames} fps={res.motion.fps:g} "
        f"data={final.get('data', float('nan')):.4g} interaction={final.get('interaction', 0.0):.4g} "
        f"penetration={final.get('penetration', 0.0):.4g}"
    )
