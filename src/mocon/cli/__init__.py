"""The ``mocon`` command. Thin: each subcommand parses its options and calls the library.

Each subcommand lives in a module of this package that registers itself on :data:`app`.
A :class:`~mocon.errors.MoconError` is printed as one line on stderr with exit status 2.
"""

from __future__ import annotations

import sys

from mocon.cli.app import app
from mocon.errors import MoconError

# Importing a command module registers its command on ``app``.
from mocon.cli import info_cmd  # noqa: E402,F401  isort: skip
from mocon.cli import track_cmd  # noqa: E402,F401  isort: skip
from mocon.cli import import_cmd  # noqa: E402,F401  isort: skip
from mocon.cli import character_cmd  # noqa: E402,F401  isort: skip
from mocon.cli import fit_cmd  # noqa: E402,F401  isort: skip
from mocon.cli import prior_cmd  # noqa: E402,F401  isort: skip
from mocon.cli import detect_cmd  # noqa: E402,F401  isort: skip
from mocon.cli import motion_prior_cmd  # noqa: E402,F401  isort: skip
from mocon.cli import capture_cmd  # noqa: E402,F401  isort: skip
from mocon.cli import eval_cmd  # noqa: E402,F401  isort: skip


def main(argv: list[str] | None = None) -> int:
    """Console-script entry point."""
    try:
        app(args=argv, prog_name="mocon")
    except MoconError as exc:
        print(f"mocon: error: {exc}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # typer ends every run this way (usage errors, --help, success)
        return int(exc.code or 0)
    return 0
