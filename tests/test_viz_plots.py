"""Plots of foot height, contacts and joint speed (matplotlib Agg, PNG and inline SVG)."""

from dataclasses import replace

import numpy as np
import pytest

from mocon.body.skeleton import FEET
from mocon.errors import MoconError
from mocon.formats.deepmimic import load_deepmimic
from mocon.kinematic.synthetic import place_on_ground
from mocon.viz import plots


@pytest.fixture(scope="module")
def walk(body):
    return place_on_ground(load_deepmimic("walk"), body)


def test_series_helpers():
    joints = np.zeros((4, 24, 3))
    joints[:, list(FEET), 2] = [[0.01, 0.2], [0.02, 0.1], [0.2, 0.03], [0.3, 0.01]]
    joints[:, :, 0] = np.arange(4)[:, None] * 0.1  # 0.1 m per frame
    speeds = plots.joint_speeds(joints, fps=30.0)
    assert speeds.shape == (3,) and speeds[0] == pytest.approx(3.0, rel=0.05)  # feet also move in z
    assert plots.joint_speeds(joints[:1], 30.0).shape == (0,)


def test_standard_plots_png_and_svg(tmp_path, body, walk):
    rng = np.random.default_rng(0)
    phys = replace(walk, trans=walk.trans + rng.normal(scale=0.01, size=walk.trans.shape))
    rest = body.rest_joints(body.zero_shape()).numpy()
    figs = plots.standard_plots({"reference": walk, "physical": phys}, rest)
    assert list(figs) == ["Foot height", "Foot contacts", "Joint speed"]
    for name, fig in figs.items():
        png = tmp_path / f"{name}.png"
        plots.save_png(fig, png)
        data = png.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
        assert width == 800 and 80 < height < 400
        svg = plots.figure_svg(fig)
        assert svg.startswith("<svg") and svg.rstrip().endswith("</svg>") and "<?xml" not in svg
        assert name.split()[-1].lower() in svg.lower()  # titles are kept as text
    # the foot-height plot draws one line per series and foot
    ax = figs["Foot height"].axes[0]
    labels = [line.get_label() for line in ax.get_lines()]
    assert {"reference, left", "reference, right", "physical, left", "physical, right"} <= set(labels)
    # contacts come from the height threshold here: the walk has both feet down at some point
    bars = figs["Foot contacts"].axes[0].collections
    assert len(bars) == 4 and all(len(b.get_paths()) > 0 for b in bars)


def test_contacts_from_the_motion_and_bad_input(body, walk):
    on = np.zeros((walk.num_frames, 2), bool)
    on[:10, 0] = True
    fig = plots.plot_contacts({"physical": on, "never": np.zeros_like(on)}, fps=walk.fps)
    bars = fig.axes[0].collections
    assert [len(b.get_paths()) for b in bars] == [1, 0, 0, 0]
    with pytest.raises(MoconError, match="contacts must be"):
        plots.plot_contacts({"x": np.zeros((5, 3), bool)}, 30.0)
    with pytest.raises(MoconError, match="joints must be"):
        plots.plot_joint_speeds({"x": np.zeros((5, 3))}, 30.0)
    with pytest.raises(MoconError, match="one frame rate"):
        plots.standard_plots({"a": walk, "b": walk.resample(15.0)}, np.zeros((24, 3)))
