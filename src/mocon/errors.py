"""The one exception type that user-facing errors raise.

Every error caused by bad input is a :class:`MoconError` whose message names the file, the frame or
the field and what was expected; the command line prints it on one line and exits non-zero.
"""

from collections.abc import Iterable


class MoconError(ValueError):
    """Bad input or an unusable file, with a message meant for the user."""


def refuse_unknown_fields(source: str, fields: Iterable[str], known: Iterable[str]) -> None:
    """Raise a :class:`MoconError` naming ``source`` and every one of ``fields`` not in ``known``."""
    known = tuple(known)
    unknown = [f for f in fields if f not in known]
    if unknown:
        names, allowed = ", ".join(map(repr, unknown)), ", ".join(known)
        raise MoconError(f"{source}: unknown field(s) {names} (known: {allowed})")
