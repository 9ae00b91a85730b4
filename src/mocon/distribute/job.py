"""One job and what became of it; :func:`execute` runs a job wherever it lands (a worker process, a Ray
task or the calling process itself).

A job is a module-level function called as ``fn(*args, **paths)``: ``paths`` name the files and folders
it reads and writes, so that a runner without a shared file system can hand it local copies instead
(:mod:`mocon.distribute.transfer`). Its return value must be small and picklable (a summary, not the
data: the data are the files). A job that raises fails alone: its error is kept as one line (a
:class:`~mocon.errors.MoconError`'s message as it is, anything else with its type) and the traceback goes
to the job's log file. A job computes on ``cpus`` threads wherever it runs: torch's (its sums are
ordered by its thread count, so that the last bits of a result do not depend on where it ran) and those
of the native libraries that read a thread count from the environment (:data:`THREAD_VARIABLES`). Of
these, libigl (the fit's scene SDF) otherwise takes every core of the machine for one job: 2 workers of
1 CPU then ran 4 threads on 2 cores, and a job run serially used 2 cores while the bench counted 1.
"""

from __future__ import annotations

import contextlib
import os
import socket
import time
import traceback
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from mocon import config
from mocon.errors import MoconError

DONE, FAILED = "done", "failed"

# The environment variables that set native libraries' thread counts. Each library reads its variable
# once per process: BLAS and OpenMP when loaded (a local worker has them from its start,
# :mod:`mocon.distribute.local`), libigl at its first call (:func:`execute` sets it before the job; a
# process that called libigl before keeps the count it had then).
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "IGL_NUM_THREADS")


def thread_environ(cpus: int) -> dict[str, str]:
    """:data:`THREAD_VARIABLES`, each set to ``cpus``."""
    return dict.fromkeys(THREAD_VARIABLES, str(max(1, cpus)))


@contextlib.contextmanager
def environ(values: Mapping[str, str]) -> Iterator[None]:
    """``os.environ`` updated with ``values`` inside the block and as it was after it."""
    before = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in before.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@dataclass(frozen=True)
class Job:
    """``fn(*args, **paths)`` named ``name``; ``outputs`` are the keys of ``paths`` it writes (files or
    folders; what it finds there from an earlier run is its resumable state). ``log`` is (key of an output
    folder, file name) of the log that takes its stdout and stderr; ``cpus`` the CPUs it computes on."""

    name: str
    fn: Callable[..., Any]
    args: tuple[Any, ...] = ()
    paths: Mapping[str, Path] = field(default_factory=dict)
    outputs: tuple[str, ...] = ()
    log: tuple[str, str] | None = None
    cpus: int = 1

    def log_path(self, paths: Mapping[str, Path] | None = None) -> Path | None:
        """The log file, under ``paths`` (the job's own by default)."""
        if self.log is None:
            return None
        key, name = self.log
        return Path((paths or self.paths)[key]) / name


@dataclass
class Outcome:
    """What a job gave: ``status`` done or failed, its return ``value`` or ``error`` (one line),
    ``seconds`` it ran, the ``host`` it ran on, how its files travelled (``transfer``: local, shared or
    store) and, for the object store, its packed outputs (``files``, unpacked by the runner)."""

    name: str
    status: str
    value: Any = None
    error: str = ""
    seconds: float = 0.0
    host: str = ""
    transfer: str = "local"
    files: bytes | None = None

    @classmethod
    def lost(cls, job: Job, why: str) -> Outcome:
        """A job whose worker died before it could answer."""
        return cls(job.name, FAILED, error=why)


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().replace("\n", " ")
    return text if isinstance(exc, MoconError) else f"{type(exc).__name__}: {text}"


@contextlib.contextmanager
def _threads(n: int) -> Iterator[None]:
    """Compute on ``n`` threads inside the block: torch's and the native libraries' (module docstring)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(max(1, n))
    try:
        with environ(thread_environ(n)):
            yield
    finally:
        torch.set_num_threads(before)


def execute(job: Job, overlay: dict[str, Any] | None = None, paths: Mapping[str, Path] | None = None,
            transfer: str = "local") -> Outcome:  # fmt: skip
    """Run ``job`` here, on ``paths`` (default: its own) with the driver's config ``overlay``."""
    paths = dict(job.paths if paths is None else paths)
    if overlay is not None and overlay != config.overlay():
        config.use_overlay(overlay)
    host = socket.gethostname()
    log = job.log_path(paths)
    t0 = time.perf_counter()
    with contextlib.ExitStack() as stack:
        stack.enter_context(_threads(job.cpus))
        if log is not None:
            log.parent.mkdir(parents=True, exist_ok=True)
            fh = stack.enter_context(open(log, "a", buffering=1, encoding="utf-8"))
            stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
            fh.write(f"mocon job {job.name}: pid {os.getpid()} on {host}, {stamp}, files {transfer}\n")
            stack.enter_context(contextlib.redirect_stdout(fh))
            stack.enter_context(contextlib.redirect_stderr(fh))
        try:
            value = job.fn(*job.args, **paths)
        except Exception as exc:  # a job fails alone; its traceback is in its log
            traceback.print_exc()
            return Outcome(job.name, FAILED, error=_one_line(exc), seconds=time.perf_counter() - t0,
                           host=host, transfer=transfer)  # fmt: skip
    return Outcome(job.name, DONE, value, seconds=time.perf_counter() - t0, host=host, transfer=transfer)
