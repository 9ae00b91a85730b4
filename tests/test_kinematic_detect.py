"""mocon detect on real people: the full-body sample images and video of Debian's ``opencv-doc``.

Needs the ``detect`` extra (``pip install -e '.[detect]'``) and ``apt-get install -y opencv-doc``
(the Makefile installs both); the tests fail, never skip, when they are missing.
"""

import gzip
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mocon.body.skeleton import COCO17_NAMES
from mocon.cli import main
from mocon.errors import MoconError
from mocon.formats.keypoints import read_kp_json
from mocon.kinematic import detect as det

DATA = Path("/usr/share/doc/opencv-doc/examples/data")
K = {name: i for i, name in enumerate(COCO17_NAMES)}


@pytest.fixture(scope="module", autouse=True)
def _backend_installed():
    try:
        det._backend()
    except MoconError as exc:
        pytest.fail(f"{exc} (the Makefile installs it: pip install -e '.[dev,detect]')")


def _sample(name: str, tmp_path: Path) -> Path:
    """A sample file of opencv-doc (decompressed into tmp_path when the package ships it gzipped)."""
    plain, packed = DATA / name, DATA / f"{name}.gz"
    if plain.is_file():
        return plain
    if packed.is_file():
        out = tmp_path / name
        with gzip.open(packed, "rb") as src, out.open("wb") as dst:
            shutil.copyfileobj(src, dst)
        return out
    pytest.fail(f"{plain} is missing: install Debian's opencv-doc (apt-get install -y opencv-doc)")


def _check_person(kp: np.ndarray, width: int, height: int, min_confident: int) -> None:
    """Plausible keypoints of one upright person in one frame."""
    conf = kp[:, 2]
    assert (conf > 0.5).sum() >= min_confident, conf
    y = kp[:, 1]
    hips = y[[K["left_hip"], K["right_hip"]]].mean()
    assert y[[K["left_ankle"], K["right_ankle"]]].mean() > hips  # y is down
    assert hips > y[[K["left_shoulder"], K["right_shoulder"]]].mean() > y[K["nose"]]
    pts = kp[conf > 0.5, :2]
    margin = 0.02 * max(width, height)
    assert (pts >= -margin).all()
    assert (pts[:, 0] <= width + margin).all() and (pts[:, 1] <= height + margin).all()


def test_map_names_match_blazepose():
    mp, _ = det._backend()
    names = [mp.solutions.pose.PoseLandmark(i).name.lower() for i in det.BLAZEPOSE_TO_COCO17]
    assert names == list(COCO17_NAMES)


def test_tiles_cover_the_image():
    tiles = det._tiles(768, 576)
    assert {t.side for t in tiles} == {288}
    cover = np.zeros((576, 768), bool)
    for t in tiles:
        assert t.x0 >= 0 and t.x0 + t.side <= 768 and t.y0 >= 0 and t.y0 + t.side <= 576
        cover[t.y0 : t.y0 + t.side, t.x0 : t.x0 + t.side] = True
    assert cover.all()


@pytest.mark.parametrize(
    ("name", "size", "x_range"),
    [
        ("messi5.jpg", (548, 342), (60, 470)),  # the kicking player
        ("basketball1.png", (640, 480), (0, 320)),  # the man on the left, fully in view
    ],
)
def test_detect_image(tmp_path, capsys, name, size, x_range):
    out = tmp_path / "kp.json"
    assert main(["detect", str(_sample(name, tmp_path)), "-o", str(out)]) == 0
    assert "with a person=1" in capsys.readouterr().out
    track = read_kp_json(out)
    assert track.num_frames == 1 and (track.width, track.height) == size and track.fps == 30.0
    kp = track.keypoints[0]
    _check_person(kp, *size, min_confident=15)
    assert x_range[0] <= kp[:, 0].min() and kp[:, 0].max() <= x_range[1]


def _leg_colour(rgb: np.ndarray, kp: np.ndarray) -> np.ndarray:
    """Median CIELAB (OpenCV's 8-bit scale, a and b centred on 0) of the pixels at the thighs' and
    shanks' midpoints and the knees."""
    import cv2

    pts = [kp[K[j]] for j in ("left_knee", "right_knee")]
    for side in ("left", "right"):
        hip, knee, ankle = f"{side}_hip", f"{side}_knee", f"{side}_ankle"
        pts += [(kp[K[hip]] + kp[K[knee]]) / 2, (kp[K[knee]] + kp[K[ankle]]) / 2]
    xy = np.round(np.array(pts)[:, :2]).astype(int)
    px = rgb[xy[:, 1], xy[:, 0]][None].astype(np.uint8)
    return np.median(cv2.cvtColor(px, cv2.COLOR_RGB2LAB)[0].astype(float), axis=0) - (0, 128, 128)


def test_detect_video(tmp_path):
    from mocon.viz.render import read_video

    out = tmp_path / "kp.json"
    video = _sample("vtest.avi", tmp_path)
    assert main(["detect", str(video), "-o", str(out), "--max-frames", "56", "--no-progress"]) == 0
    track = read_kp_json(out)
    assert track.num_frames == 56 and track.fps == 10.0 and (track.width, track.height) == (768, 576)
    conf = track.keypoints[..., 2]
    seen = (conf > 0).any(axis=1)
    # the pedestrians are small: found through the tiled search; the one followed is hidden behind the
    # lamp-post sign (~19-22), then crossed by a man in dark trousers (~23-40) with whom they stop:
    # no person there, and found again when the two stand apart
    assert seen[:18].all(), seen
    assert not seen[19:23].any(), seen
    assert seen[46:56].sum() >= 5, seen
    for kp in track.keypoints[seen]:
        _check_person(kp, 768, 576, min_confident=12)
    # The person found first (in blue jeans) is followed throughout: their keypoint centre moves at
    # walking pace (~5-8 px per frame here), also across the frames they were hidden, and every frame
    # with a person has the jeans under its leg keypoints (the man who crosses them wears black: with
    # the position gate alone the track took him at frames 23-35, and then a pedestrian in jeans 200 px
    # to the right who enters at frame 36; where BlazePose's legs spanned both, one leg was black).
    frames = np.flatnonzero(seen)
    centre = np.array([kp[kp[:, 2] > 0.5, :2].mean(axis=0) for kp in track.keypoints[seen]])
    steps = np.linalg.norm(np.diff(centre, axis=0), axis=1) / np.diff(frames)
    assert (steps < 10).all(), steps
    rgb = [f for _, f in zip(range(56), read_video(video), strict=False)]
    legs = np.array([_leg_colour(rgb[i], track.keypoints[i]) for i in frames])
    assert (legs[:, 2] < -8).all(), np.round(legs, 1)  # blue (CIELAB b < 0), not black or grey


def test_detect_folder_of_images(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    for i, name in enumerate(("basketball1.png", "basketball2.png")):
        shutil.copy(_sample(name, tmp_path), folder / f"frame_{i + 1:03d}.png")
    track = det.detect(folder, fps=25)
    assert track.num_frames == 2 and track.fps == 25.0 and (track.width, track.height) == (640, 480)
    for kp in track.keypoints:
        _check_person(kp, 640, 480, min_confident=15)


def test_unreadable_video_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "broken.avi"
    bad.write_bytes(b"RIFF not really a video" * 100)
    out = tmp_path / "kp.json"
    assert main(["detect", str(bad), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "broken.avi" in err and "not a readable video" in err
    assert not out.exists() and list(tmp_path.iterdir()) == [bad]


def test_no_person_is_a_clear_error(tmp_path, capsys):
    _, cv2 = det._backend()
    blank = tmp_path / "wall.png"
    cv2.imwrite(str(blank), np.full((96, 128, 3), 200, np.uint8))
    out = tmp_path / "kp.json"
    assert main(["detect", str(blank), "-o", str(out)]) == 2
    assert "no person found" in capsys.readouterr().err
    assert not out.exists()


def test_missing_extra_names_the_install_command(monkeypatch, tmp_path):
    monkeypatch.setitem(__import__("sys").modules, "mediapipe", None)
    with pytest.raises(MoconError, match=r"pip install 'mocon\[detect\]'"):
        det.detect(_sample("messi5.jpg", tmp_path))


MEDIAPIPE_LOG_MARKS = ("XNNPACK", "inference_feedback_manager", "NORM_RECT", "W0000")


def _mocon(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """``python -m mocon ARGS`` in a fresh process (MediaPipe logs once per process), this checkout's code."""
    import mocon

    env = {**os.environ, "PYTHONPATH": str(Path(mocon.__file__).parents[1])}
    return subprocess.run([sys.executable, "-m", "mocon", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)  # fmt: skip


def test_mediapipe_log_lines_stay_out_of_the_terminal_unless_verbose(tmp_path):
    _, cv2 = det._backend()
    img = cv2.imread(str(_sample("messi5.jpg", tmp_path)))
    video = tmp_path / "tiny.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, img.shape[1::-1])
    for _ in range(2):
        writer.write(img)
    writer.release()
    quiet = _mocon("detect", str(video), "-o", "kp.json", cwd=tmp_path)
    assert quiet.returncode == 0 and "with a person=2" in quiet.stdout, quiet.stderr
    assert not [m for m in MEDIAPIPE_LOG_MARKS if m in quiet.stderr], quiet.stderr
    assert "detect tiny.avi" in quiet.stderr  # the progress bar still shows
    loud = _mocon("detect", str(video), "-o", "kp.json", "--verbose", "--no-progress", cwd=tmp_path)
    assert loud.returncode == 0 and "XNNPACK" in loud.stderr and "W0000" in loud.stderr, loud.stderr


def test_captured_native_stderr_is_replayed_only_on_failure(capfd):
    with det.native_stderr_captured():
        os.write(2, b"native chatter\n")
        print("python message", file=sys.stderr)
    assert capfd.readouterr().err == "python message\n"
    with pytest.raises(RuntimeError), det.native_stderr_captured():
        os.write(2, b"native error context\n")
        raise RuntimeError("boom")
    assert "native error context" in capfd.readouterr().err
