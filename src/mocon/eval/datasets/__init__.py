"""Loaders for the public benchmarks, each yielding :class:`Sequence` records.

``load_dataset(name, root)`` yields the paper's test split by default (Neural MoCon, section
"Datasets"): Human3.6M S9 and S11 at 25 Hz, GPA sequences 0, 34 and 52, 3DOH sequences 13, 27 and 29;
AMASS (training data, no test split) yields every clip. Which files and layouts each loader reads is
documented in its module: :mod:`.h36m`, :mod:`.gpa`, :mod:`.oh3d`, :mod:`.amass`.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from typing import Any

from mocon.errors import MoconError
from mocon.eval.datasets.amass import load_amass
from mocon.eval.datasets.common import Sequence
from mocon.eval.datasets.gpa import load_gpa
from mocon.eval.datasets.h36m import load_h36m
from mocon.eval.datasets.oh3d import load_oh3d

LOADERS: dict[str, Callable[..., Iterator[Sequence]]] = {
    "h36m": load_h36m,
    "gpa": load_gpa,
    "3doh": load_oh3d,
    "amass": load_amass,
}
ALIASES = {"human3.6m": "h36m", "human36m": "h36m", "3doh50k": "3doh", "oh3d": "3doh"}
_SELECTOR = {"h36m": "subjects", "gpa": "sequences", "3doh": "sequences", "amass": "sequences"}


def load_dataset(
    name: str, root: str | os.PathLike[str], sequences: Any = None, **options: Any
) -> Iterator[Sequence]:
    """Yield the sequences of benchmark ``name`` under ``root``.

    ``sequences`` overrides the default test split: subjects for Human3.6M (e.g. ``["S9"]``), sequence
    numbers for GPA and 3DOH (``"all"`` for every 3DOH sequence), relative npz paths for AMASS. Other
    keyword options go to the loader (e.g. ``fps``, ``cameras``, ``view``, ``body``).
    """
    key = ALIASES.get(name.lower(), name.lower())
    if key not in LOADERS:
        raise MoconError(f"unknown dataset {name!r}; known: {', '.join(LOADERS)}")
    if sequences is not None:
        options[_SELECTOR[key]] = sequences
    return LOADERS[key](root, **options)


__all__ = ["LOADERS", "Sequence", "load_amass", "load_dataset", "load_gpa", "load_h36m", "load_oh3d"]
