"""The typer application that the command modules register on."""

from typing import Annotated

import typer

app = typer.Typer(
    name="mocon",
    help="Physics-based human motion capture from monocular video (Neural MoCon).",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)


@app.callback()
def _root() -> None:
    """Physics-based human motion capture from monocular video (Neural MoCon)."""


# --quiet of the commands that show progress bars.
Quiet = Annotated[bool, typer.Option("--quiet", help="No progress bars.")]

# The --camera option of the commands that read a camera file (mocon.kinematic.camera_files).
CAMERA_HELP = (
    "Camera file: our JSON (K or fx/fy/cx/cy, R, t, width, height), an OpenCV calibration "
    "(.yml/.xml/.json) or an Anipose / Pose2Sim .toml (FILE.toml#NAME picks a camera)."
)
