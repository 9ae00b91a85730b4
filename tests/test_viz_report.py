"""The HTML report: metrics table, inline plots, relative video; opened in headless Chromium."""

import os
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from mocon.errors import MoconError
from mocon.viz import plots, render, report

CHROMIUM = os.environ.get("MOCON_CHROMIUM", "/usr/bin/chromium")
ROWS = {
    "reference (kinematic)": {"MPJPE": 81.25, "PA-MPJPE": 60.5, "e_S": 6.75, "sigma_S": 4.25, "e_fz": 21.5,
                              "foot_skating": 0.125, "penetration": 12.75},
    "physical": {"mpjpe": 72.5, "pa_mpjpe": 54.6, "e_s": 3.8, "sigma_s": 2.4, "e_fz": 14.4,
                 "foot_skating": 0.0625, "penetration": 0.0},
    "ground truth": {"foot_skating": 0.03125, "penetration": 1.5, "mpjpe": None},
}  # fmt: skip


class _Doc(HTMLParser):
    """Tables as lists of rows of cell texts, and every element's attributes by tag."""

    def __init__(self):
        super().__init__()
        self.tables: dict[str, list[list[str]]] = {}
        self.elements: dict[str, list[dict[str, str]]] = {}
        self._table = None
        self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.elements.setdefault(tag, []).append(a)
        if tag == "span" and self._cell is not None:  # the unit under a column title
            self._cell.append(" ")
        if tag == "table":
            self._table = self.tables.setdefault(a.get("id", ""), [])
        elif tag == "tr" and self._table is not None:
            self._table.append([])
        elif tag in ("td", "th") and self._table is not None:
            self._cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._table[-1].append(" ".join("".join(self._cell).split()))
            self._cell = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def _parse(text: str) -> _Doc:
    doc = _Doc()
    doc.feed(text)
    return doc


def _figures():
    t = np.arange(20)
    joints = np.zeros((20, 24, 3))
    joints[:, :, 0] = t[:, None] * 0.03
    joints[:, 10, 2] = 0.1 * np.abs(np.sin(t / 3))
    joints[:, 11, 2] = 0.1 * np.abs(np.cos(t / 3))
    series = {"reference": joints, "physical": joints * 1.01}
    return {
        "Foot height": plots.plot_foot_height(series, 30.0),
        "Joint speed": plots.plot_joint_speeds(series, 30.0),
    }


def test_table_has_the_given_numbers_and_the_video_tag(tmp_path):
    path = report.write_report(tmp_path, ROWS, _figures(), "render.mp4", info={"clip": "walk"})
    assert path == tmp_path / "report.html"
    text = path.read_text()
    doc = _parse(text)
    table = doc.tables["metrics"]
    header = table[0]
    assert header[:8] == ["motion", "MPJPE mm", "PA-MPJPE mm", "eS mm", "σS mm", "efz mm", "Foot skating %",
                          "Penetration mm"]  # fmt: skip
    assert table[1] == ["reference (kinematic)", "81.2", "60.5", "6.8", "4.2", "21.5", "12.5", "12.8"]
    assert table[2] == ["physical", "72.5", "54.6", "3.8", "2.4", "14.4", "6.2", "0.0"]
    assert table[3] == ["ground truth", "–", "–", "–", "–", "–", "3.1", "1.5"]
    # the unrounded values travel in data-value
    values = [float(a["data-value"]) for a in doc.elements["td"] if "data-value" in a]
    assert 81.25 in values and 0.0625 in values and 54.6 in values
    (video,) = doc.elements["video"]
    assert video["src"] == "render.mp4" and "controls" in video
    assert len(doc.elements["svg"]) >= 2  # plots inlined
    # self-contained: nothing fetched but the video
    for tag, attr in (("script", "src"), ("link", "href"), ("img", "src")):
        for a in doc.elements.get(tag, []):
            assert attr not in a or a[attr].startswith("data:"), (tag, a)


def test_columns_plots_and_errors(tmp_path):
    html_text = report.report_html({"x": {"MPJPE": 1.0, "accel": 2.5}}, None, None, title="t <&>")
    table = _parse(html_text).tables["metrics"]
    assert table[0][-1] == "accel" and table[1] == ["x", "1.0", "–", "–", "–", "–", "–", "–", "2.500"]
    assert "<video" not in html_text and "t &lt;&amp;&gt;" in html_text
    png = tmp_path / "p.png"
    plots.save_png(_figures()["Foot height"], png)
    page = report.report_html({}, {"from file": png, "bytes": png.read_bytes()}, "v/render.mp4")
    assert page.count('src="data:image/png;base64,') == 2 and 'src="v/render.mp4"' in page
    with pytest.raises(MoconError, match="relative"):
        report.write_report(tmp_path, ROWS, None, str(tmp_path / "render.mp4"))
    with pytest.raises(MoconError, match="no such file"):
        report.report_html({}, {"gone": tmp_path / "missing.png"})
    with pytest.raises(MoconError, match="expected"):
        report.report_html({}, {"bad": 3})
    assert not (tmp_path / "report.html").exists()


def test_metrics_row():
    rng = np.random.default_rng(1)
    gt = rng.normal(size=(10, 24, 3)) * 0.2 + [0, 0, 1.0]
    pred = gt + 0.01
    row = report.metrics_row(pred, 30.0, gt)
    assert set(row) == {"mpjpe", "pa_mpjpe", "e_s", "sigma_s", "e_fz", "foot_skating", "penetration"}
    assert row["mpjpe"] == pytest.approx(0.0, abs=1e-9) and row["e_fz"] == pytest.approx(10.0)
    assert set(report.metrics_row(pred, 30.0)) == {"foot_skating", "penetration"}


def _chromium(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    exe = shutil.which(CHROMIUM) or shutil.which("chromium")
    assert exe, (
        f"headless Chromium not found at {CHROMIUM}: install Debian's 'chromium' package "
        "(scripts/install_sysdeps.sh does)"
    )
    flags = [
        "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--mute-audio", f"--user-data-dir={cwd / 'chromium-profile'}",
    ]  # fmt: skip
    return subprocess.run([exe, *flags, *args], cwd=cwd, capture_output=True, text=True, timeout=120)


def test_report_in_headless_chromium(tmp_path, body_character):
    char, motion = body_character
    render.render_side_by_side(char, motion, motion, tmp_path / "render.mp4", width=160, height=120,
                               progress=False)  # fmt: skip
    path = report.write_report(tmp_path, ROWS, _figures(), "render.mp4")
    url = path.resolve().as_uri()
    dom = _chromium("--dump-dom", url, cwd=tmp_path)
    assert dom.returncode == 0, dom.stderr[-2000:]
    doc = _parse(dom.stdout)
    table = doc.tables["metrics"]
    assert len(table) == 4 and table[2][:2] == ["physical", "72.5"]
    (video,) = doc.elements["video"]
    assert video["src"] == "render.mp4"
    shot = tmp_path / "shot.png"
    res = _chromium(f"--screenshot={shot}", "--window-size=1280,900", url, cwd=tmp_path)
    assert res.returncode == 0 and shot.is_file(), res.stderr[-2000:]
    from PIL import Image

    img = np.asarray(Image.open(shot).convert("RGB"))
    assert img.shape == (900, 1280, 3)
    assert img.reshape(-1, 3).std(axis=0).max() > 30  # not a blank page
    # the rendered video's first frame is painted: its sky and the characters' colours are on screen
    r, g, b = (img[..., k].astype(int) for k in range(3))
    assert ((b > r + 50) & (b > g + 15)).sum() > 50  # blue reference
    assert ((r > b + 60) & (r > g + 20)).sum() > 50  # orange physical
    if os.environ.get("MOCON_KEEP_SCREENSHOT"):
        shutil.copy(shot, os.environ["MOCON_KEEP_SCREENSHOT"])


@pytest.fixture(scope="module")
def body_character():
    from mocon.body import load_body_model
    from mocon.character import build_character
    from mocon.formats.deepmimic import load_deepmimic
    from mocon.kinematic.synthetic import place_on_ground

    body = load_body_model("free")
    return build_character(body), place_on_ground(load_deepmimic("walk").slice(0, 8), body)
