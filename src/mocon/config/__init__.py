"""Tuning kept as data: the paper's tables and the defaults of every stage, as YAML files."""

from __future__ import annotations

from functools import cache
from importlib import resources
from typing import Any

import yaml


@cache
def load(name: str) -> dict[str, Any]:
    """The parsed ``config/<name>.yaml`` shipped with the package (cached; do not mutate)."""
    text = resources.files("mocon.config").joinpath(f"{name}.yaml").read_text()
    return yaml.safe_load(text)
