"""The typer application that the command modules register on."""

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
