"""How a job's files reach a machine that does not share the driver's file system, and come back.

Shared file system: the driver writes a probe file (a random token) beside the outputs; a task that reads
the same token there works on the driver's paths directly, checkpoints included, so a task that dies
loses nothing that was checkpointed.

No shared file system: the driver packs each of the job's paths that exists (inputs, and the outputs'
state from an earlier run, e.g. checkpoints) into one tar archive that travels through Ray's object
store. The task unpacks it into a temporary folder, runs the job on those copies (each path keeps its
file or folder name, so formats read from a suffix still work), packs its outputs and returns them with
its outcome; the driver unpacks them over its own paths. A task that dies there loses what it did since
it started: the next run starts it again from what the driver holds.
"""

from __future__ import annotations

import io
import secrets
import tarfile
from collections.abc import Iterable, Mapping
from pathlib import Path

PROBE_NAME = ".mocon-probe"


def write_probe(root: Path) -> tuple[Path, str]:
    """Write a fresh token into ``root/.mocon-probe``; returns (path, token)."""
    token = secrets.token_hex(16)
    root = root.resolve()
    root.mkdir(parents=True, exist_ok=True)
    path = root / PROBE_NAME
    path.write_text(token)
    return path, token


def sees_probe(path: Path, token: str) -> bool:
    """Whether this machine reads ``token`` in ``path`` (it shares the driver's file system)."""
    try:
        return path.read_text() == token
    except OSError:
        return False


def pack(paths: Mapping[str, Path], keys: Iterable[str]) -> bytes:
    """A tar archive of ``paths[key]`` for each key whose file or folder exists, stored as ``key/<name>``."""
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as tar:
        for key in keys:
            p = Path(paths[key])
            if p.exists():
                tar.add(p, arcname=f"{key}/{p.name}")
    return buf.getvalue()


def local_paths(paths: Mapping[str, Path], root: Path) -> dict[str, Path]:
    """Where a job's paths live when unpacked under ``root``."""
    return {key: root / key / Path(p).name for key, p in paths.items()}


def unpack(data: bytes, root: Path) -> None:
    """Unpack an archive of :func:`pack` under ``root`` (so that ``root/key/<name>`` are the paths)."""
    root.mkdir(parents=True, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(data), mode="r") as tar:
        tar.extractall(root, filter="data")


def unpack_onto(data: bytes, paths: Mapping[str, Path]) -> None:
    """Unpack an archive of :func:`pack` over the original ``paths`` (files replaced, folders merged)."""
    with tarfile.open(fileobj=io.BytesIO(data), mode="r") as tar:
        groups: dict[str, list[tarfile.TarInfo]] = {}
        for m in tar.getmembers():
            key, _, rest = m.name.partition("/")
            m.name = rest
            groups.setdefault(key, []).append(m)
        for key, members in groups.items():
            tar.extractall(Path(paths[key]).parent, members=members, filter="data")
