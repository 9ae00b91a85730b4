"""``mocon eval DATASET --methods ... -o OUT/``: the paper's tables (see :mod:`mocon.eval.harness`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from mocon.cli.app import app
from mocon.cli.where import Ray, Workers, where
from mocon.errors import MoconError

DEFAULT_OUT = Path("out/eval")
METHODS_HELP = (
    "Comma-separated: kinematic, kl-only, uniform, no-interaction, gaussian, cmaes, no-reproj, "
    "gt-reference, full; or all."
)


@app.command("eval")
def eval_(
    dataset: Annotated[str, typer.Argument(help="embedded, or h36m | gpa | 3doh | amass with --root.")],
    methods: Annotated[str, typer.Option(help=METHODS_HELP)] = "all",
    root: Annotated[Path | None, typer.Option(help="Folder of a real benchmark's files.")] = None,
    out: Annotated[Path, typer.Option("-o", "--out", help="Output folder (a rerun resumes).")] = DEFAULT_OUT,
    size: Annotated[str, typer.Option(
        help="ci (short cases, small N/K), medium (whole cases, N=200 K=10) or full (paper: N=1000 K=20)."
    )] = "ci",
    prior: Annotated[Path | None, typer.Option(help="Prior weights (default: the shipped ones).")] = None,
    kl_prior: Annotated[Path | None, typer.Option(help="KL-only prior weights for kl-only.")] = None,
    trials: Annotated[int | None, typer.Option(help="Tracking trials per case (default 1).")] = None,
    max_sequences: Annotated[int | None, typer.Option(help="Real datasets: first sequences only.")] = None,
    seed: Annotated[int, typer.Option(help="Seed of the observations and the first trial.")] = 0,
    threads: Annotated[int, typer.Option(help="Simulation threads.")] = 2,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress lines.")] = False,
    workers: Workers = None,
    ray: Ray = None,
) -> None:  # fmt: skip
    """Evaluate methods on a benchmark: MPJPE, PA-MPJPE, e_S, sigma_S, e_fz, foot skating (and the
    ground truth's), success, the share of frames scored, s/frame."""
    from mocon.eval.harness import EvalOptions, eval_dataset

    opts = EvalOptions(size=size, prior=prior, kl_prior=kl_prior, trials=trials, seed=seed, threads=threads,
                       progress=not quiet)  # fmt: skip
    extra = {} if max_sequences is None else {"max_sequences": max_sequences}
    log = None if quiet else (lambda s: typer.echo(s, err=True))
    at = where(workers, ray, threads)
    rep = eval_dataset(dataset, methods, out, root=root, opts=opts, log=log, where=at, **extra)
    typer.echo(rep.markdown)
    typer.echo(rep.csv)
    typer.echo(f"computed {rep.computed} result(s); tables in {rep.files['markdown']}, {rep.files['csv']}")
    if rep.failed:
        first = next(iter(rep.failed.items()))
        raise MoconError(f"{len(rep.failed)} case(s) failed ({first[0]}: {first[1]}); rerun to resume them")
