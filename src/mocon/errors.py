"""The one exception type that user-facing errors raise.

Every error caused by bad input is a :class:`MoconError` whose message names the file, the frame or
the field and what was expected; the command line prints it on one line and exits non-zero.
"""


class MoconError(ValueError):
    """Bad input or an unusable file, with a message meant for the user."""
