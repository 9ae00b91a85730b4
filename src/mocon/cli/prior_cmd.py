"""``mocon prior-data`` and ``mocon prior-train``: the neural distribution prior's dataset and training."""

from pathlib import Path
from typing import Annotated

import typer

from mocon.cli.app import Quiet, app
from mocon.cli.where import Ray, Workers, where


@app.command("prior-data")
def prior_data(
    clips: Annotated[list[str], typer.Argument(help="DeepMimic clip names (walk, run, ...) or clip files.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Dataset directory (shards, meta.json).")],
    pairs: Annotated[int, typer.Option(help="Number of (state, reference) pairs.")] = 640,
    seed: Annotated[int, typer.Option(help="Seed of the pair choice, noise and CMA-ES.")] = 0,
    pseudo_gt: Annotated[str | None, typer.Option(
        "--pseudo-gt", help="cmaes | beam (default: prior.yaml dataset.pseudo_gt).")] = None,
    workers: Workers = None,
    ray: Ray = None,
    quiet: Quiet = False,
) -> None:
    """Write (state, reference) pairs with their pseudo ground truth (CMA-ES or the tracker's beam,
    prior.yaml dataset.pseudo_gt); a rerun resumes."""
    from mocon.prior.dataset import write_dataset

    settings = None
    if pseudo_gt is not None:
        from mocon.prior.dataset import prior_config

        settings = {**prior_config()["dataset"], "pseudo_gt": pseudo_gt}
    r = write_dataset(clips, output, pairs=pairs, seed=seed, where=where(workers, ray, cpus=1),
                      settings=settings, progress=not quiet)  # fmt: skip
    head = f"{output}: {r['shards']} shards ({r['done']} written, {r['skipped']} already there)"
    if "pairs" in r:  # the beam pseudo ground truth (prior.yaml dataset.pseudo_gt)
        typer.echo(f"{head}; {r['pairs']} pairs from the {r['done']} clips tracked now "
                   f"({r['tracked']} to their end)")  # fmt: skip
    else:
        typer.echo(f"{head}; mean L_sam of dq=0 {r['zero_loss']:.3f}, of CMA-ES best {r['best_loss']:.3f}")


@app.command("prior-train")
def prior_train(
    data_dir: Annotated[Path, typer.Argument(help="Dataset directory written by `mocon prior-data`.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Weights directory.")],
    stage: Annotated[str, typer.Option(help="kl (pre-training) or two-branch.")] = "kl",
    epochs: Annotated[int | None, typer.Option(help="Epochs (default: prior.yaml train.epochs).")] = None,
    resume: Annotated[bool, typer.Option(help="Continue from the stage's last checkpoint.")] = False,
    seed: Annotated[int | None, typer.Option(help="Seed (default: prior.yaml train.seed).")] = None,
) -> None:
    """Train the prior: KL pre-training, then the two-branch stage (initialised from the first)."""
    from mocon.prior.train import train

    r = train(data_dir, output, stage=stage, epochs=epochs, resume=resume, seed=seed)
    typer.echo(f"{r['weights']}: {r['epochs']} epochs, last loss {r['last']}")
