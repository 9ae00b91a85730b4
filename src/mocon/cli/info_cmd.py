"""``mocon info MOTION``: frames, fps, duration and body model of a motion file."""

from pathlib import Path
from typing import Annotated

import typer

from mocon.cli.app import app
from mocon.motion import Motion


@app.command()
def info(motion: Annotated[Path, typer.Argument(help="A motion npz (ours or AMASS).")]) -> None:
    """Print frames, fps, duration and body model of a motion file."""
    m = Motion.load(motion)
    contacts = "yes" if m.contacts is not None else "no"
    typer.echo(
        f"{motion}: frames={m.num_frames} fps={m.fps:g} duration={m.duration:.3f}s "
        f"body_model={m.body_model} betas={m.shape.size} gender={m.gender} contacts={contacts}"
    )
