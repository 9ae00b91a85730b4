"""Plots of a capture: foot height, foot contacts and joint speeds over time (matplotlib, Agg).

Every plot function takes named series (``{"reference": ..., "physical": ..., "ground truth": ...}``)
and returns a :class:`matplotlib.figure.Figure` drawn on the Agg canvas, without pyplot (no global
backend state, safe in threads and under pytest). :func:`figure_svg` turns a figure into an SVG
string to inline in HTML, :func:`save_png` writes a PNG (atomically).

* Foot height: the height of the SMPL foot joints (:data:`mocon.body.skeleton.FEET`) above the ground,
  left solid, right dashed; the ground and, dotted, where a foot counts as down
  (:func:`mocon.eval.metrics.foot_contacts`: within ``foot_contact_height`` of its standing height).
* Foot contacts: one bar row per series and foot, filled where the foot is in contact: the motion's
  own ``contacts`` when it has them (the simulator's touch sensors), else
  :func:`mocon.eval.metrics.foot_contacts`.
* Joint speed: per frame, the mean over the 24 joints of ``||x_{t+1} - x_t|| * fps`` (m/s), the
  quantity whose differences e_S measures; jitter shows as spikes.
"""

from __future__ import annotations

import io
import os
import re
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from mocon import config
from mocon.body.skeleton import FEET
from mocon.errors import MoconError
from mocon.eval.metrics import GroundHeight, flat_ground, foot_contacts, foot_heights, standing_heights
from mocon.fileio import atomic_path
from mocon.motion import Motion

# One colour per series name, in the order the report uses; other names cycle through the rest.
SERIES_COLOURS = {
    "reference": "#3f7fee",
    "physical": "#e6852f",
    "ground truth": "#3a3a3a",
}
_CYCLE = ("#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf")


def _colour(name: str, i: int) -> str:
    key = name.lower()
    for k, c in SERIES_COLOURS.items():
        if key.startswith(k):
            return c
    return _CYCLE[i % len(_CYCLE)]


def _figure(height: float = 2.6) -> tuple[Figure, object]:
    fig = Figure(figsize=(8.0, height), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def motion_joints(motion: Motion, rest_joints: np.ndarray) -> np.ndarray:
    """(T, 24, 3) world joint positions of ``motion`` on the rest skeleton ``rest_joints`` (24, 3)."""
    import torch

    from mocon.body.kinematics import forward_kinematics

    with torch.no_grad():
        joints, _ = forward_kinematics(
            torch.as_tensor(motion.poses, dtype=torch.float64),
            torch.as_tensor(motion.trans, dtype=torch.float64),
            torch.as_tensor(np.asarray(rest_joints), dtype=torch.float64),
        )
    return joints.numpy()


def _check_joints(name: str, joints: np.ndarray) -> np.ndarray:
    j = np.asarray(joints, dtype=np.float64)
    if j.ndim != 3 or j.shape[-1] != 3 or j.shape[0] < 1:
        raise MoconError(f"series {name!r}: joints must be (T, J, 3), got {j.shape}")
    return j


def joint_speeds(joints: np.ndarray, fps: float) -> np.ndarray:
    """(T - 1,) mean joint speed (m/s) between consecutive frames."""
    j = np.asarray(joints, dtype=np.float64)
    if j.shape[0] < 2:
        return np.zeros(0)
    return np.linalg.norm(np.diff(j, axis=0), axis=-1).mean(axis=1) * fps


def plot_foot_height(
    series: Mapping[str, np.ndarray],
    fps: float,
    *,
    feet: Sequence[int] = FEET,
    ground: GroundHeight = flat_ground,
    contact_height: float | None = None,
) -> Figure:
    """Foot height (cm) over time for each named (T, 24, 3) joint series; dotted: each foot's contact
    threshold (its standing height + ``contact_height``, default ``config/eval.yaml``)."""
    h = config.load("eval")["foot_contact_height"] if contact_height is None else contact_height
    fig, ax = _figure()
    for i, (name, joints) in enumerate(series.items()):
        z = foot_heights(_check_joints(name, joints), feet, ground) * 100.0
        t = np.arange(z.shape[0]) / fps
        c = _colour(name, i)
        ax.plot(t, z[:, 0], color=c, lw=1.4, label=f"{name}, left")
        ax.plot(t, z[:, 1], color=c, lw=1.4, ls="--", label=f"{name}, right")
        for f, ls in ((0, ":"), (1, "-.")):
            ax.axhline((standing_heights(z / 100.0)[f] + h) * 100.0, color=c, lw=0.6, ls=ls)
    ax.axhline(0.0, color="#888888", lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("foot height (cm)")
    ax.set_title("Foot height above the ground")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


def plot_contacts(series: Mapping[str, np.ndarray], fps: float) -> Figure:
    """Contact intervals: for each named (T, 2) bool series (left, right foot), one row per foot."""
    rows = [(name, np.asarray(c, dtype=bool)) for name, c in series.items()]
    for name, c in rows:
        if c.ndim != 2 or c.shape[1] != 2:
            raise MoconError(f"series {name!r}: contacts must be (T, 2), got {c.shape}")
    fig, ax = _figure(0.9 + 0.38 * 2 * max(len(rows), 1))
    labels = []
    y = 0
    for i, (name, c) in enumerate(rows):
        colour = _colour(name, i)
        for foot, side in enumerate(("left", "right")):
            on = np.r_[False, c[:, foot], False].astype(np.int8)
            starts = np.flatnonzero(np.diff(on) == 1)
            stops = np.flatnonzero(np.diff(on) == -1)
            spans = [(s / fps, (e - s) / fps) for s, e in zip(starts, stops, strict=True)]
            ax.broken_barh(spans, (y - 0.35, 0.7), facecolors=colour, alpha=1.0 if foot == 0 else 0.6)
            labels.append(f"{name}, {side}")
            y += 1
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    ax.set_ylim(-0.6, max(len(labels), 1) - 0.4)
    ax.invert_yaxis()
    t_end = max((c.shape[0] for _, c in rows), default=1) / fps
    ax.set_xlim(0.0, t_end)
    if not any(c.any() for _, c in rows):
        ax.text(0.5, 0.5, "no foot contact", transform=ax.transAxes, ha="center", va="center", color="#888")
    ax.set_xlabel("time (s)")
    ax.set_title("Foot contacts")
    ax.grid(axis="x", alpha=0.3)
    return fig


def plot_joint_speeds(series: Mapping[str, np.ndarray], fps: float) -> Figure:
    """Mean joint speed (m/s) over time for each named (T, 24, 3) joint series."""
    fig, ax = _figure()
    for i, (name, joints) in enumerate(series.items()):
        v = joint_speeds(_check_joints(name, joints), fps)
        t = (np.arange(v.shape[0]) + 0.5) / fps
        ax.plot(t, v, color=_colour(name, i), lw=1.4, label=name)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("mean joint speed (m/s)")
    ax.set_title("Joint speed")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


def standard_plots(
    motions: Mapping[str, Motion],
    rest_joints: np.ndarray,
    *,
    ground: GroundHeight = flat_ground,
) -> dict[str, Figure]:
    """The three plots for named motions (all at one frame rate, posed on ``rest_joints``):
    ``{"Foot height": ..., "Foot contacts": ..., "Joint speed": ...}``."""
    if not motions:
        raise MoconError("no motions to plot")
    fps = {float(m.fps) for m in motions.values()}
    if len(fps) != 1:
        raise MoconError(f"motions to plot must share one frame rate, got {sorted(fps)}")
    rate = fps.pop()
    joints = {name: motion_joints(m, rest_joints) for name, m in motions.items()}
    contacts = {
        name: m.contacts if m.contacts is not None else foot_contacts(joints[name], ground=ground)
        for name, m in motions.items()
    }
    return {
        "Foot height": plot_foot_height(joints, rate, ground=ground),
        "Foot contacts": plot_contacts(contacts, rate),
        "Joint speed": plot_joint_speeds(joints, rate),
    }


def figure_svg(fig: Figure) -> str:
    """The figure as an ``<svg>`` element to inline in HTML (no XML prolog; text kept as text)."""
    import matplotlib

    buf = io.StringIO()
    with matplotlib.rc_context({"svg.fonttype": "none"}):
        fig.savefig(buf, format="svg")
    text = buf.getvalue()
    start = text.find("<svg")
    if start < 0:
        raise MoconError("matplotlib wrote no <svg> element")
    return re.sub(r"<!--.*?-->", "", text[start:], flags=re.S).strip()


def figure_png(fig: Figure, dpi: int = 100) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def save_png(fig: Figure, path: str | os.PathLike[str], dpi: int = 100) -> None:
    """Write the figure as a PNG file, atomically."""
    data = figure_png(fig, dpi)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
