"""``mocon motion-prior-train SOURCES... -o weights.pt``: train the latent motion prior of the fit.

Sources: folders of AMASS-format npz motions, npz files, or DeepMimic clip names (``walk``, ``kick``,
...). See :mod:`mocon.kinematic.motion_prior` for the model, the augmentation and the command that made
the shipped weights. The weights are written atomically.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from mocon.cli.app import Quiet, app
from mocon.errors import MoconError


@app.command("motion-prior-train")
def motion_prior_train(
    sources: Annotated[list[str], typer.Argument(help="Folders / npz motions / DeepMimic clip names.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Weights file (.pt) to write.")],
    epochs: Annotated[int, typer.Option(help="Epochs (each: 4 batches of 32 random windows).")] = 400,
    seed: Annotated[int, typer.Option(help="Random seed.")] = 0,
    threads: Annotated[int, typer.Option(help="Torch CPU threads.")] = 1,
    latent: Annotated[int | None, typer.Option(help="Latent size per frame (default: PriorConfig).")] = None,
    hidden: Annotated[int | None, typer.Option(help="GRU width (default: PriorConfig).")] = None,
    kl: Annotated[float | None, typer.Option(help="Weight of the KL term (default: PriorConfig).")] = None,
    quiet: Quiet = False,
) -> None:
    """Train the motion VAE (GRU encoder/decoder, one latent per frame) on pose sequences."""
    from dataclasses import replace

    import torch

    from mocon.kinematic.motion_prior import PriorConfig, load_training_motions, save_prior, train_prior

    if epochs < 1:
        raise MoconError(f"--epochs must be at least 1, got {epochs}")
    given = {"latent": latent, "hidden": hidden, "kl": kl}
    for name, value in given.items():
        if value is not None and value <= 0:
            raise MoconError(f"--{name} must be positive, got {value}")
    config = replace(PriorConfig(), **{k: v for k, v in given.items() if v is not None})
    torch.set_num_threads(max(1, threads))
    motions = load_training_motions(sources)
    model = train_prior(motions, epochs=epochs, seed=seed, config=config, progress=not quiet)
    meta = {"sources": [str(s) for s in sources], "epochs": epochs, "seed": seed}
    save_prior(model, output, meta=meta)
    frames = sum(len(m) for m in motions)
    typer.echo(f"{output}: trained on {len(motions)} motions ({frames} frames), {epochs} epochs")
