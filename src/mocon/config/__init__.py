"""Tuning kept as data: the paper's tables and the defaults of every stage, as YAML files.

``MOCON_CONFIG=overlay.yaml`` merges a user's overlay over the shipped files: a mapping from a config
name to the values that replace the shipped ones (nested mappings merge key by key, anything else
replaces), e.g. ``{control: {samplers: {uniform: {scale: 0.5}}}}``. Unknown names or keys are an error.
A process that runs jobs for another (:mod:`mocon.distribute`) is handed that process's overlay with
:func:`use_overlay`, so a worker on another machine computes with the same settings without the file.
"""

from __future__ import annotations

import os
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from mocon.errors import MoconError

OVERLAY_ENV = "MOCON_CONFIG"
_given: dict[str, Any] | None = None  # an overlay handed over by use_overlay; None: read MOCON_CONFIG


def merged(base: dict[str, Any], over: dict[str, Any], where: str) -> dict[str, Any]:
    """``over`` merged over ``base``, nested mappings key by key; a key ``base`` lacks is an error
    naming ``where``."""
    out = dict(base)
    for key, value in over.items():
        if key not in base:
            raise MoconError(f"{where}: unknown key {key!r} (known: {', '.join(map(str, base))})")
        if isinstance(base[key], dict) and isinstance(value, dict):
            out[key] = merged(base[key], value, f"{where}.{key}")
        else:
            out[key] = value
    return out


def use_overlay(data: dict[str, Any] | None) -> None:
    """Compute with the overlay ``data`` (as :func:`overlay` gave it elsewhere) instead of reading
    ``MOCON_CONFIG``; ``None`` goes back to the environment variable."""
    global _given
    _given = data
    _overlay.cache_clear()
    load.cache_clear()


def overlay() -> dict[str, Any]:
    """The overlay in force in this process (``{}`` without one)."""
    return _overlay()


@cache
def _overlay() -> dict[str, Any]:
    if _given is not None:
        return _given
    path = os.environ.get(OVERLAY_ENV)
    if not path:
        return {}
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as e:
        raise MoconError(f"{OVERLAY_ENV}={path}: cannot read the config overlay ({e})") from e
    if not isinstance(data, dict):
        raise MoconError(
            f"{OVERLAY_ENV}={path}: expected a mapping of config names, got {type(data).__name__}"
        )
    return data


@cache
def load(name: str) -> dict[str, Any]:
    """The parsed ``config/<name>.yaml`` shipped with the package, with the ``MOCON_CONFIG`` overlay's
    ``name`` section merged over it (cached; do not mutate)."""
    text = resources.files("mocon.config").joinpath(f"{name}.yaml").read_text()
    data = yaml.safe_load(text)
    over = _overlay()
    unknown = set(over) - {
        p.name[:-5] for p in resources.files("mocon.config").iterdir() if p.name.endswith(".yaml")
    }
    if unknown:
        raise MoconError(f"{OVERLAY_ENV}: unknown config name(s) {', '.join(sorted(unknown))}")
    if name in over:
        data = merged(data, over[name], f"{OVERLAY_ENV} {name}")
    return data
