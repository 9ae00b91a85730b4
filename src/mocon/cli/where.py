"""The options that say where many jobs run (``--workers``, ``--ray``), shared by the commands that
distribute them (capture over many inputs, eval, prior-data; :mod:`mocon.distribute`)."""

from __future__ import annotations

from typing import Annotated

import typer

from mocon.distribute import Where, default_workers

Workers = Annotated[int | None, typer.Option(
    help="Local worker processes (default: the CPU count over the CPUs of one job; 1: in this process).")]
Ray = Annotated[str | None, typer.Option(
    "--ray", metavar="auto|ADDRESS",
    help="Run each job as a Ray task on the cluster at ADDRESS (auto: the one `ray start` began here); "
         "needs Ray, the extra mocon\\[cluster].")]  # fmt: skip


def where(workers: int | None, ray: str | None, cpus: int) -> Where:
    """Where the jobs of ``cpus`` CPUs each run."""
    return Where(workers=default_workers(cpus) if workers is None else workers, ray=ray)
