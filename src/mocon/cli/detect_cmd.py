"""``mocon detect VIDEO|IMAGE|FOLDER -o kp.json``: 2D COCO-17 keypoints of one person with BlazePose.

Needs the optional extra ``pip install 'mocon[detect]'`` (MediaPipe BlazePose, OpenCV); see
:mod:`mocon.kinematic.detect`. The output ``kp.json`` (frame rate from the video, image size) is written
atomically: on an unreadable input, or when no frame shows a person, nothing is written.
"""

from pathlib import Path
from typing import Annotated

import typer

from mocon.cli.app import app
from mocon.errors import MoconError


@app.command("detect")
def detect(
    source: Annotated[str, typer.Argument(help="A video, an image, or a folder of images (in name order).")],
    out: Annotated[Path, typer.Option("-o", "--out", help="Output keypoints (.json, kp.json format).")],
    fps: Annotated[
        float | None, typer.Option(help="Frame rate of the track (default: the video's, else 30).")
    ] = None,
    max_frames: Annotated[int | None, typer.Option(help="Stop after this many frames or images.")] = None,
    static: Annotated[
        bool | None,
        typer.Option(
            "--static/--tracking", help="Each frame on its own (default for images) or tracked (video)."
        ),
    ] = None,
    min_confidence: Annotated[float, typer.Option(help="BlazePose detection/tracking threshold.")] = 0.5,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
    verbose: Annotated[bool, typer.Option("--verbose", help="Show MediaPipe's own log lines.")] = False,
) -> None:
    """Detect the 2D keypoints (COCO-17 + confidence) of one person and write a kp.json."""
    if out.suffix.lower() != ".json":
        raise MoconError(f"{out}: keypoints are written as a .json file (kp.json format)")
    from mocon.kinematic.detect import detect_to_file

    track = detect_to_file(
        source,
        out,
        fps=fps,
        max_frames=max_frames,
        static=static,
        min_confidence=min_confidence,
        progress=progress,
        verbose=verbose,
    )
    found = int((track.keypoints[..., 2] > 0).any(axis=1).sum())
    typer.echo(
        f"{out}: keypoints frames={track.num_frames} with a person={found} fps={track.fps:g} "
        f"size={track.width}x{track.height} from {source}"
    )
