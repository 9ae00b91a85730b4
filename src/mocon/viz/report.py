"""The HTML report of a capture: metrics table, plots and the rendered video, in one file.

:func:`write_report` writes ``report.html`` into a folder, atomically. The page is self-contained (inline
CSS, plots inlined as SVG or as base64 PNG, no script, nothing fetched) except the video, which is
referenced by a path relative to the page (``<video src="render.mp4">``), so the folder can be moved
or served as it is.

Metrics table. One row per motion (e.g. ``"reference (kinematic)"``, ``"physical"``,
``"ground truth"``), given as ``{row name: {metric key: value}}``; the columns are
:data:`METRIC_COLUMNS` in that order (keys matched case-insensitively, ``-``/space = ``_``, so
``"PA-MPJPE"`` is ``pa_mpjpe``), then any other keys in the order first seen. A missing or ``None``
value shows as an en dash. Values are those of :mod:`mocon.eval.metrics`: millimetres, except foot
skating, a share shown in percent. Each cell keeps the unformatted value in ``data-value``.
:func:`metrics_row` computes a row from joint positions.
"""

from __future__ import annotations

import base64
import html
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from mocon.errors import MoconError
from mocon.eval.metrics import GroundHeight, flat_ground
from mocon.fileio import atomic_path

REPORT_NAME = "report.html"


@dataclass(frozen=True)
class Column:
    key: str
    title: str  # HTML
    unit: str
    scale: float = 1.0  # displayed = value * scale
    digits: int = 1
    hint: str = ""


METRIC_COLUMNS: tuple[Column, ...] = (
    Column("mpjpe", "MPJPE", "mm", hint="mean per-joint position error, root-relative"),
    Column("pa_mpjpe", "PA-MPJPE", "mm", hint="MPJPE after Procrustes alignment"),
    Column("e_s", "e<sub>S</sub>", "mm", hint="smoothness error (PhysCap)"),
    Column("sigma_s", "&sigma;<sub>S</sub>", "mm", hint="standard deviation of the smoothness error"),
    Column("e_fz", "e<sub>fz</sub>", "mm", hint="foot height error"),
    Column("foot_skating", "Foot skating", "%", scale=100.0, hint="share of contact frames with sliding"),
    Column("penetration", "Penetration", "mm", hint="mean depth of the lowest point below the ground"),
)
_ALIASES = {
    "pampjpe": "pa_mpjpe",
    "es": "e_s",
    "sigmas": "sigma_s",
    "efz": "e_fz",
    "skating": "foot_skating",
    "ground_penetration": "penetration",
}


def _norm_key(key: str) -> str:
    k = str(key).strip().lower().replace("-", "_").replace(" ", "_")
    return _ALIASES.get(k.replace("_", ""), _ALIASES.get(k, k))


def metrics_row(
    joints: np.ndarray,
    fps: float,
    gt: np.ndarray | None = None,
    *,
    ground: GroundHeight = flat_ground,
    points: np.ndarray | None = None,
) -> dict[str, float]:
    """The table's metrics of (T, 24, 3) ``joints``: the accuracy ones against ``gt`` when given, foot
    skating and penetration (of ``points`` (T, P, 3), default the joints) always."""
    from mocon.eval import metrics as mt

    j = np.asarray(joints, dtype=np.float64)
    row: dict[str, float] = {}
    if gt is not None:
        g = np.asarray(gt, dtype=np.float64)
        row["mpjpe"] = mt.mpjpe(j, g)
        row["pa_mpjpe"] = mt.pa_mpjpe(j, g)
        if j.shape[0] >= 2:
            row["e_s"], row["sigma_s"] = mt.smoothness_error(j, g)
        row["e_fz"] = mt.foot_height_error(j, g)
    row["foot_skating"] = mt.foot_skating(j, fps, ground=ground)
    row["penetration"] = mt.ground_penetration(j if points is None else points, ground=ground)
    return row


def _columns(rows: Mapping[str, Mapping[str, Any]]) -> list[Column]:
    cols = list(METRIC_COLUMNS)
    known = {c.key for c in cols}
    for metrics in rows.values():
        for key in metrics:
            k = _norm_key(key)
            if k not in known:
                known.add(k)
                cols.append(Column(k, html.escape(str(key)), "", digits=3))
    return cols


def _cell(value: Any, col: Column) -> str:
    if value is None:
        return '<td class="na">&ndash;</td>'
    try:
        v = float(value)
    except (TypeError, ValueError):
        return f"<td>{html.escape(str(value))}</td>"
    if not math.isfinite(v):
        return f'<td class="na" data-value="{v}">{html.escape(str(v))}</td>'
    return f'<td data-value="{v!r}">{v * col.scale:.{col.digits}f}</td>'


def metrics_table(rows: Mapping[str, Mapping[str, Any]]) -> str:
    """The ``<table id="metrics">`` of the rows (module docstring)."""
    cols = _columns(rows)
    head = "".join(
        f'<th title="{html.escape(c.hint)}">{c.title}'
        + (f'<span class="unit">{html.escape(c.unit)}</span>' if c.unit else "")
        + "</th>"
        for c in cols
    )
    body = []
    for name, metrics in rows.items():
        values = {_norm_key(k): v for k, v in metrics.items()}
        cells = "".join(_cell(values.get(c.key), c) for c in cols)
        body.append(f'<tr><th scope="row">{html.escape(str(name))}</th>{cells}</tr>')
    return (
        '<table id="metrics">\n<thead><tr><th scope="col">motion</th>'
        + head
        + "</tr></thead>\n<tbody>\n"
        + "\n".join(body)
        + "\n</tbody>\n</table>"
    )


def _plot_html(title: str, plot: Any) -> str:
    """One plot: a matplotlib Figure (inlined as SVG), an SVG string, PNG bytes or a PNG/SVG file."""
    if hasattr(plot, "savefig"):
        from mocon.viz.plots import figure_svg

        inner = figure_svg(plot)
    elif isinstance(plot, str) and plot.lstrip().startswith("<svg"):
        inner = plot
    elif isinstance(plot, (bytes, bytearray)):
        inner = _img(bytes(plot), "image/png", title)
    elif isinstance(plot, (str, os.PathLike)):
        p = Path(plot)
        if not p.is_file():
            raise MoconError(f"plot {title!r}: {p}: no such file")
        if p.suffix.lower() == ".svg":
            text = p.read_text()
            inner = text[text.find("<svg") :]
        elif p.suffix.lower() == ".png":
            inner = _img(p.read_bytes(), "image/png", title)
        else:
            raise MoconError(f"plot {title!r}: {p}: expected a .png or .svg file")
    else:
        raise MoconError(f"plot {title!r}: expected a matplotlib Figure, SVG text, PNG bytes or a file")
    return f'<figure class="plot"><figcaption>{html.escape(title)}</figcaption>{inner}</figure>'


def _img(data: bytes, mime: str, alt: str) -> str:
    b64 = base64.b64encode(data).decode("ascii")
    return f'<img alt="{html.escape(alt)}" src="data:{mime};base64,{b64}">'


_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:24px auto;max-width:1280px;
color:#222;background:#fafafa;padding:0 16px}
h1{font-size:1.5em;margin:0 0 4px}h2{font-size:1.15em;margin:28px 0 8px;border-bottom:1px solid #ddd}
.meta{color:#666;font-size:.9em;margin:0 0 12px}
table{border-collapse:collapse;background:#fff;font-variant-numeric:tabular-nums}
th,td{border:1px solid #ddd;padding:6px 10px;text-align:right}
thead th{background:#f0f0f0;text-align:center}tbody th{text-align:left;font-weight:600}
td.na{color:#aaa;text-align:center}.unit{display:block;font-weight:400;color:#777;font-size:.8em}
video{max-width:100%;background:#000;border:1px solid #ccc}
figure.plot{margin:12px 0;background:#fff;border:1px solid #e4e4e4;padding:8px}
figure.plot svg,figure.plot img{max-width:100%;height:auto;display:block}
figcaption{font-weight:600;margin-bottom:4px}
dl.info{display:grid;grid-template-columns:max-content auto;gap:2px 12px;font-size:.9em}
dl.info dt{color:#666}dl.info dd{margin:0}
"""


def report_html(
    metrics_rows: Mapping[str, Mapping[str, Any]],
    plots: Mapping[str, Any] | None = None,
    video_name: str | None = None,
    *,
    title: str = "mocon capture report",
    info: Mapping[str, Any] | None = None,
) -> str:
    """The report page as a string (see :func:`write_report`)."""
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f'<p class="meta">generated by mocon, {stamp}</p>',
    ]
    if info:
        esc = html.escape
        items = "".join(f"<dt>{esc(str(k))}</dt><dd>{esc(str(v))}</dd>" for k, v in info.items())
        parts.append(f'<dl class="info">{items}</dl>')
    if video_name:
        src = html.escape(Path(video_name).as_posix(), quote=True)
        parts += [
            "<h2>Video</h2>",
            f'<video id="render" controls loop muted playsinline preload="metadata" src="{src}">'
            f'<a href="{src}">{html.escape(Path(video_name).name)}</a></video>',
        ]
    parts += ["<h2>Metrics</h2>", metrics_table(metrics_rows)]
    if plots:
        parts.append("<h2>Plots</h2>")
        parts += [_plot_html(name, plot) for name, plot in plots.items()]
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def write_report(
    out_dir: str | os.PathLike[str],
    metrics_rows: Mapping[str, Mapping[str, Any]],
    plots: Mapping[str, Any] | None = None,
    video_name: str | None = None,
    *,
    title: str = "mocon capture report",
    info: Mapping[str, Any] | None = None,
    name: str = REPORT_NAME,
) -> Path:
    """Write ``out_dir/report.html`` (atomically) and return its path.

    ``metrics_rows``: ``{row name: {metric: value}}`` (module docstring). ``plots``: ``{title: plot}``
    with matplotlib Figures, SVG strings, PNG bytes or PNG/SVG files. ``video_name``: the video's path
    relative to ``out_dir`` (it is not checked nor copied; absolute paths are refused, they would not
    travel with the folder).
    """
    if video_name is not None and Path(video_name).is_absolute():
        raise MoconError(f"video {video_name}: give its path relative to the report folder {out_dir}")
    page = report_html(metrics_rows, plots, video_name, title=title, info=info)
    path = Path(out_dir) / name
    with atomic_path(path) as tmp:
        tmp.write_text(page, encoding="utf-8")
    return path


def write_index(out_dir: str | os.PathLike[str], rows: list[Mapping[str, Any]], name: str = "index.html",
                title: str = "mocon capture: inputs") -> Path:  # fmt: skip
    """Write the index page of a batch (atomically) and return its path.

    ``rows``: one per input with ``name`` (its folder under ``out_dir``), ``status``, ``frames``,
    ``success``, ``seconds``, ``error`` and ``metrics`` (``{metric: value}`` of its physical motion). The
    page lists the inputs with links to their reports and videos, then the metrics table of those done.
    """
    out = Path(out_dir)
    esc = html.escape
    body = []
    for r in rows:
        folder = out / str(r["name"])
        files = [f for f in (REPORT_NAME, "video.mp4", "log.txt") if (folder / f).is_file()]
        links = " ".join(f'<a href="{esc(str(r["name"]))}/{f}">{f}</a>' for f in files)
        success = "" if r.get("success") is None else f"{100 * float(r['success']):.0f}%"
        seconds = "" if r.get("seconds") is None else f"{float(r['seconds']):.1f}"
        cells = [esc(str(r["status"])), esc(str(r.get("frames") or "")), success, seconds, links,
                 esc(str(r.get("error") or ""))]  # fmt: skip
        row = "".join(f"<td>{c}</td>" for c in cells)
        body.append(f'<tr><th scope="row">{esc(str(r["name"]))}</th>{row}</tr>')
    titles = ("input", "status", "frames", "success", "seconds", "files", "error")
    head = "".join(f"<th>{h}</th>" for h in titles)
    done = {str(r["name"]): r.get("metrics") or {} for r in rows if r.get("metrics")}
    page = "\n".join([
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{esc(title)}</title><style>{_CSS}</style></head><body>", f"<h1>{esc(title)}</h1>",
        f'<p class="meta">{len(rows)} inputs, {sum(r["status"] == "done" for r in rows)} done; '
        f"generated by mocon, {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')}</p>",
        f'<table id="inputs"><thead><tr>{head}</tr></thead><tbody>', *body, "</tbody></table>",
        "<h2>Physical motion</h2>", metrics_table(done) if done else "<p>none done yet</p>",
        "</body></html>",
    ]) + "\n"  # fmt: skip
    path = out / name
    with atomic_path(path) as tmp:
        tmp.write_text(page, encoding="utf-8")
    return path
