"""``mocon import SOURCE -o OUT``: bring a motion (or a 2D keypoint track) into mocon's formats.

SOURCE is a DeepMimic clip name (``walk``, ``humanoid3d_walk``; the clips in the pybullet wheel) or
clip file (``.txt``), an AMASS / mocon npz, a BVH file, or 2D keypoints (AlphaPose / COCO / mocon JSON,
or an OpenPose folder). Motions are written as an AMASS-style npz, keypoints as a ``kp.json``. On bad
input the command prints one line naming the file and field, exits non-zero and writes nothing.
"""

from pathlib import Path
from typing import Annotated

import typer

from mocon.cli.app import app
from mocon.errors import MoconError
from mocon.motion import Motion

_MOTION_SUFFIXES = (".npz", ".bvh", ".txt")
_KEYPOINT_SUFFIXES = (".json",)


def _load_motion(source: str, fps: float | None, bvh_scale: float, bvh_up: str) -> Motion:
    from mocon.formats import bvh, deepmimic

    path = Path(source)
    suffix = path.suffix.lower()
    if suffix in _MOTION_SUFFIXES and not path.is_file():
        raise MoconError(f"{path}: no such file")
    if suffix == ".npz":
        motion = Motion.load(path)
    elif suffix == ".bvh":
        motion, _ = bvh.read_bvh(path, scale=bvh_scale, up=bvh_up)
    else:  # a DeepMimic clip name or .txt clip file
        return deepmimic.load_deepmimic(source, fps=fps)
    return motion if fps is None else motion.resample(fps)


@app.command("import")
def import_(
    source: Annotated[
        str, typer.Argument(help="DeepMimic clip name, AMASS npz, BVH, or keypoint JSON/folder.")
    ],
    out: Annotated[Path, typer.Option("-o", "--out", help="Output: .npz for motions, .json for keypoints.")],
    fps: Annotated[
        float | None, typer.Option(help="Resample the motion / set the keypoint frame rate.")
    ] = None,
    bvh_scale: Annotated[float, typer.Option(help="BVH lengths times this are metres (0.01 for cm).")] = 1.0,
    bvh_up: Annotated[str, typer.Option(help="Up axis of a BVH file: y or z.")] = "y",
) -> None:
    """Import a motion or a 2D keypoint track and write it in mocon's format."""
    if fps is not None and not fps > 0:
        raise MoconError(f"--fps must be positive, got {fps}")
    src = Path(source)
    if src.is_dir() or src.suffix.lower() in _KEYPOINT_SUFFIXES:
        from mocon.formats.keypoints import read_keypoints, write_kp_json

        if out.suffix.lower() != ".json":
            raise MoconError(f"{out}: keypoints are written as a .json file (kp.json format)")
        track = read_keypoints(src, fps=fps)
        write_kp_json(out, track)
        typer.echo(f"{out}: keypoints frames={track.num_frames} fps={track.fps:g} from {src}")
        return
    if out.suffix.lower() != ".npz":
        raise MoconError(f"{out}: motions are written as an .npz file")
    motion = _load_motion(source, fps, bvh_scale, bvh_up)
    motion.save(out)
    typer.echo(
        f"{out}: frames={motion.num_frames} fps={motion.fps:g} duration={motion.duration:.3f}s "
        f"from {motion.source}"
    )
