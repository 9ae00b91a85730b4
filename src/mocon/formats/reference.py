"""A reference motion named on a command line: a motion file or a DeepMimic clip.

``mocon track``, the prior's dataset (``mocon prior-data``) and the benches take either a FreeBody /
AMASS-style motion ``.npz`` (:meth:`mocon.motion.Motion.load`, e.g. the real captures that
``scripts/fetch_real_motion.py`` writes) or the short name of a DeepMimic clip of the pybullet wheel
(``walk``, ``run``, ...; retargeted onto ``body`` by :func:`mocon.formats.deepmimic.load_deepmimic`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from mocon.errors import MoconError
from mocon.motion import Motion

CLIP_FPS = 30.0  # a DeepMimic clip's rate when none is asked for: the tracker's sampling rate


def is_motion_file(ref: str | os.PathLike[str]) -> bool:
    """Whether ``ref`` names a motion file (an existing file, or any ``.npz`` path) rather than a clip."""
    p = Path(ref)
    return p.is_file() or p.suffix == ".npz"


def _motion_file(ref: str | os.PathLike[str]) -> Path | None:
    """The motion file ``ref`` names (an error when it does not exist), or None for a clip name."""
    if not is_motion_file(ref):
        return None
    if not Path(ref).is_file():
        raise MoconError(f"{ref}: no such motion file")
    return Path(ref)


def reference_name(ref: str | os.PathLike[str]) -> str:
    """A short name for ``ref``: the clip's name or the file's stem; an error when it names neither."""
    path = _motion_file(ref)
    if path is not None:
        return path.stem
    from mocon.formats.deepmimic import read_clip

    return read_clip(ref).name


def load_reference(ref: str | os.PathLike[str], fps: float | None = None, body: Any = None) -> Motion:
    """The motion ``ref`` names (module text) at ``fps``; None: a file at its own rate, a clip at
    :data:`CLIP_FPS`. A DeepMimic clip is retargeted onto ``body`` (default the FreeBody model)."""
    path = _motion_file(ref)
    if path is not None:
        motion = Motion.load(path)
        return motion if fps is None or abs(motion.fps - fps) < 1e-9 else motion.resample(fps)
    from mocon.formats.deepmimic import is_clip, load_deepmimic

    if not is_clip(ref):
        raise MoconError(f"{ref}: no such file (a motion .npz or a DeepMimic clip name)")
    if body is None:
        from mocon.body import load_body_model

        body = load_body_model("free")
    return load_deepmimic(ref, fps=CLIP_FPS if fps is None else fps, body=body)
