"""Jobs on this machine: one after the other in this process, or on a pool of worker processes.

The pool starts ``workers`` processes (``spawn``: nothing of the driver's state is inherited but the
environment), each computing on ``cpus`` threads (the thread variables of
:data:`~mocon.distribute.job.THREAD_VARIABLES` are in its environment from its start, before any
library that reads them is loaded), and
hands each idle one the next job. A worker that dies (killed, out of memory) takes only its job with it:
that job is started again up to ``retries`` times, else reported failed, and a fresh worker takes its
place.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from mocon.distribute.job import Job, Outcome, environ, execute, thread_environ


def run_serial(jobs: Iterable[Job], overlay: dict[str, Any], started: Callable[[Job], None],
               finished: Callable[[Job, Outcome], None]) -> None:  # fmt: skip
    """Run the jobs one after the other in this process."""
    for job in jobs:
        started(job)
        finished(job, execute(job, overlay))


def _worker_main(conn: Connection) -> None:
    """A pool worker: run the jobs it is sent until it is sent None."""
    while (msg := conn.recv()) is not None:
        job, overlay = msg
        conn.send(execute(job, overlay))


@dataclass
class _Worker:
    process: Any
    conn: Connection
    job: Job | None = None


def _start(ctx: Any, cpus: int) -> _Worker:
    parent, child = ctx.Pipe()
    process = ctx.Process(target=_worker_main, args=(child,), daemon=True)
    with environ(thread_environ(cpus)):  # the spawned interpreter starts with this process's environment
        process.start()
    child.close()
    return _Worker(process, parent)


def run_pool(jobs: Iterable[Job], workers: int, retries: int, overlay: dict[str, Any],
             started: Callable[[Job], None], finished: Callable[[Job, Outcome], None]) -> None:  # fmt: skip
    """Run the jobs on ``workers`` local worker processes (module docstring)."""
    pending = deque(jobs)
    if not pending:
        return
    ctx = mp.get_context("spawn")
    cpus = max(j.cpus for j in pending)
    pool = [_start(ctx, cpus) for _ in range(min(workers, len(pending)))]
    deaths: dict[str, int] = {}
    dispatched: set[str] = set()
    try:
        while True:
            for w in pool:
                if w.job is None and pending:
                    w.job = pending.popleft()
                    w.conn.send((w.job, overlay))
                    if w.job.name not in dispatched:  # a retried job is still the same running one
                        dispatched.add(w.job.name)
                        started(w.job)
            busy = [w for w in pool if w.job is not None]
            if not busy:
                return
            wait([w.conn for w in busy] + [w.process.sentinel for w in busy])
            for i, w in enumerate(pool):
                if w.job is None:
                    continue
                job, outcome = w.job, None
                if w.conn.poll():
                    with contextlib.suppress(EOFError, OSError):  # a closed pipe: the worker is dying
                        outcome = w.conn.recv()
                elif w.process.is_alive():
                    continue
                w.job = None
                if outcome is None:  # the worker died with the job
                    w.process.join()
                    pool[i] = _start(ctx, cpus)
                    deaths[job.name] = deaths.get(job.name, 0) + 1
                    if deaths[job.name] <= retries:
                        pending.appendleft(job)
                        continue
                    outcome = Outcome.lost(job, f"its worker process died (exit code {w.process.exitcode})")
                finished(job, outcome)
    finally:
        for w in pool:
            if w.process.is_alive():
                with contextlib.suppress(OSError):
                    w.conn.send(None)
        for w in pool:
            w.process.join(timeout=5)
            if w.process.is_alive():
                w.process.terminate()
