"""``mocon character -o char.xml``: write the MuJoCo model of the physical character for a body shape."""

from pathlib import Path
from typing import Annotated

import mujoco
import numpy as np
import typer

from mocon.cli.app import app
from mocon.errors import MoconError
from mocon.fileio import atomic_path


def _parse_shape(text: str | None, num_betas: int) -> np.ndarray:
    if text is None:
        return np.zeros(num_betas)
    p = Path(text)
    if p.suffix == ".npz" and p.is_file():  # a motion file: use its shape
        from mocon.motion import Motion

        vals = Motion.load(p).shape
    else:
        try:
            vals = np.array([float(x) for x in text.replace(",", " ").split()], dtype=np.float64)
        except ValueError:
            msg = f"--shape must be numbers (e.g. '0.5,-1') or a motion npz, got {text!r}"
            raise MoconError(msg) from None
    if vals.size > num_betas:
        raise MoconError(f"--shape has {vals.size} values; the body model has {num_betas}")
    out = np.zeros(num_betas)
    out[: vals.size] = vals
    return out


@app.command()
def character(
    output: Annotated[Path, typer.Option("-o", "--output", help="MJCF file to write.")],
    shape: Annotated[
        str | None, typer.Option(help="Shape coefficients ('0.5,-1,...', rest zero) or a motion npz.")
    ] = None,
    body: Annotated[str, typer.Option(help="Body model: free (embedded) or smpl.")] = "free",
    smpl_path: Annotated[Path | None, typer.Option(help="SMPL model file/folder for --body smpl.")] = None,
) -> None:
    """Write the MuJoCo model (MJCF) of the physical character for a body shape, on a flat floor."""
    from mocon.body import load_body_model
    from mocon.character import build_character
    from mocon.sim.mjcf import character_mjcf

    model = load_body_model(body, None if smpl_path is None else str(smpl_path))
    ch = build_character(model, _parse_shape(shape, model.num_betas))
    xml = character_mjcf(ch)
    try:
        m = mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise MoconError(f"MuJoCo rejected the generated model: {exc}") from None
    with atomic_path(output) as tmp:
        Path(tmp).write_text(xml)
    typer.echo(
        f"{output}: mass={float(m.body_mass.sum()):.1f} kg nq={m.nq} nv={m.nv} actuators={m.nu} "
        f"standing_height={ch.standing_height:.3f} m body_model={ch.body_model}"
    )
