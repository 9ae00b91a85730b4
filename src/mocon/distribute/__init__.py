"""Many independent jobs, run where the user says: this process, local worker processes or a Ray cluster.

``mocon capture`` over many inputs, ``mocon eval``'s cases and ``mocon prior-data``'s shards are each a
list of :class:`~mocon.distribute.job.Job` handed to :func:`run_jobs`. Every job's results are files it
writes atomically and resumes from, so what a run finished is skipped by the caller on the next run and
what it left unfinished continues from its checkpoints. One job that fails (an error, or its worker
dying) is reported in its :class:`~mocon.distribute.job.Outcome` and does not stop the others. One
progress bar shows the batch; a job's own output goes to its log file.

Where (:class:`Where`): ``workers == 1`` runs the jobs in this process one after the other;
``workers > 1`` on that many local processes (:mod:`mocon.distribute.local`); ``ray`` set (``auto`` or
a cluster address) as Ray tasks (:mod:`mocon.distribute.ray_tasks`), with the files on a shared file
system or through the object store (:mod:`mocon.distribute.transfer`). Settings: ``config/batch.yaml``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from mocon import config
from mocon.distribute.job import DONE, FAILED, Job, Outcome
from mocon.distribute.progress import BatchBar
from mocon.errors import MoconError

__all__ = ["DONE", "FAILED", "Job", "Outcome", "Where", "default_workers", "run_jobs"]


@dataclass(frozen=True)
class Where:
    """Where jobs run: ``ray`` (``auto`` or an address) when set, else ``workers`` local processes."""

    workers: int = 1
    ray: str | None = None


def default_workers(cpus: int) -> int:
    """As many local workers of ``cpus`` CPUs each as this machine has room for."""
    return max(1, (os.cpu_count() or 1) // max(1, cpus))


def run_jobs(
    jobs: Sequence[Job],
    where: Where,
    root: Path,
    on_outcome: Callable[[Job, Outcome], None] | None = None,
    skipped: int = 0,
    desc: str = "batch",
    progress: bool = True,
) -> list[Outcome]:
    """Run ``jobs`` (unique names) and return their outcomes in their order.

    ``root`` is the folder the outputs live under (the shared-file-system probe goes there);
    ``on_outcome(job, outcome)`` is called in this process as each job ends (its files are in place by
    then); ``skipped`` jobs finished earlier count as done on the bar.
    """
    names = [j.name for j in jobs]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise MoconError(f"two jobs named {', '.join(dup)}: give the inputs distinct names")
    if where.workers < 1:
        raise MoconError(f"--workers must be >= 1, got {where.workers}")
    settings = config.load("batch")
    overlay = config.overlay()
    outcomes: dict[str, Outcome] = {}
    bar = BatchBar(len(jobs) + skipped, skipped, desc, progress)

    def started(_job: Job) -> None:
        bar.started()

    def finished(job: Job, outcome: Outcome) -> None:
        outcomes[job.name] = outcome
        if on_outcome is not None:
            on_outcome(job, outcome)
        bar.finished(outcome)

    try:
        if where.ray is not None:
            from mocon.distribute.ray_tasks import run_ray
            from mocon.distribute.transfer import write_probe

            probe, token = write_probe(root)
            try:
                run_ray(jobs, where.ray, int(settings["retries"]), overlay, (str(probe), token),
                        str(settings["transfer"]), started, finished)  # fmt: skip
            finally:
                probe.unlink(missing_ok=True)
        elif where.workers == 1:
            from mocon.distribute.local import run_serial

            run_serial(jobs, overlay, started, finished)
        else:
            from mocon.distribute.local import run_pool

            run_pool(jobs, where.workers, int(settings["retries"]), overlay, started, finished)
    finally:
        bar.close()
    return [outcomes[n] for n in names]
