"""``mocon capture`` over many inputs, on a local Ray instance started here and on local processes."""

import csv
import json
import os
import signal
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mocon import config
from mocon.body import load_body_model
from mocon.cli import main
from mocon.distribute import Where
from mocon.formats.deepmimic import load_deepmimic
from mocon.formats.keypoints import write_kp_json
from mocon.kinematic.synthetic import observe, place_on_ground
from mocon.motion import Motion
from mocon.pipeline.batch import capture_batch
from mocon.pipeline.capture import CaptureOptions, capture

CLIPS = {"walk": 8, "run": 8, "kick": 8}
OPTS = CaptureOptions(sampler="uniform", num_samples=40, num_saved=4, threads=1, fit_iterations_scale=0.1,
                      motion_prior="none", render=False, progress=False)  # fmt: skip
OVERLAY = "fit: {interaction: {sdf_resolution: 32}}\n"  # a coarse scene SDF: the fit in ~0.5 s


def _use_overlay(path: Path, text: str) -> None:
    path.write_text(text)
    os.environ[config.OVERLAY_ENV] = str(path)
    config.use_overlay(None)


@pytest.fixture(scope="module")
def overlay(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "overlay.yaml"
    _use_overlay(path, OVERLAY)
    yield path
    os.environ.pop(config.OVERLAY_ENV, None)
    config.use_overlay(None)


def _keypoints(folder: Path, clip: str, frames: int) -> Path:
    body = load_body_model("free")
    truth = place_on_ground(load_deepmimic(clip, fps=30.0).slice(0, frames), body)
    path = folder / f"{clip}.json"
    write_kp_json(path, observe(truth, body, seed=1).track())
    return path


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> list[Path]:
    folder = tmp_path_factory.mktemp("inputs")
    return [_keypoints(folder, c, n) for c, n in CLIPS.items()]


@pytest.fixture(scope="module")
def singles(tmp_path_factory, overlay, inputs) -> Path:
    """Each input captured on its own, in this process."""
    out = tmp_path_factory.mktemp("single")
    for p in inputs:
        capture(p, out / p.stem, OPTS)
    return out


@pytest.fixture(scope="module")
def ray_batch(tmp_path_factory, overlay, local_ray, inputs) -> Path:
    out = tmp_path_factory.mktemp("ray_batch")
    res = capture_batch(inputs, out, OPTS, Where(ray="auto"))
    assert res.computed == 3 and not res.failed
    return out


def assert_same_capture(a: Path, b: Path) -> None:
    """The same numbers in two captures' files."""
    for name in ("reference.npz", "physical.npz"):
        ma, mb = Motion.load(a / name), Motion.load(b / name)
        for field in ("poses", "trans", "shape"):
            np.testing.assert_array_equal(getattr(ma, field), getattr(mb, field), err_msg=f"{a}/{name}")
    for name in ("metrics.json", "diagnostics.csv", "physical.bvh"):
        assert (a / name).read_text() == (b / name).read_text(), a / name


def _summary(out: Path) -> dict[str, dict[str, str]]:
    with open(out / "summary.csv") as fh:
        return {r["name"]: r for r in csv.DictReader(fh)}


def test_ray_batch_gives_the_files_of_single_captures(ray_batch, singles, inputs):
    for p in inputs:
        assert_same_capture(ray_batch / p.stem, singles / p.stem)
        status = json.loads((ray_batch / p.stem / "status.json").read_text())
        assert status["status"] == "done" and status["transfer"] == "shared"
        assert (ray_batch / p.stem / "log.txt").read_text().startswith(f"mocon job {p.stem}: pid ")
    rows = _summary(ray_batch)
    assert list(rows) == list(CLIPS)
    for name, row in rows.items():
        alone = json.loads((singles / name / "metrics.json").read_text())  # as tracked alone
        frames = alone["frames"]
        assert row["status"] == "done" and int(row["frames"]) == frames > 0 and row["error"] == ""
        assert int(row["resets"]) == len(alone["resets"])
        assert float(row["seconds"]) > 0 and row["penetration"] != ""
    html = (ray_batch / "index.html").read_text()
    assert all(f"{c}/log.txt" in html for c in CLIPS)


def test_local_processes_give_what_ray_gives(tmp_path, overlay, ray_batch, inputs):
    res = capture_batch(inputs, tmp_path, OPTS, Where(workers=2))
    assert res.computed == 3 and not res.failed
    for p in inputs:
        assert_same_capture(tmp_path / p.stem, ray_batch / p.stem)


def test_object_store_transfer_gives_the_same_files(tmp_path, local_ray, singles, inputs):
    _use_overlay(tmp_path / "store.yaml", OVERLAY + "batch: {transfer: store}\n")
    try:
        res = capture_batch(inputs[:2], tmp_path / "out", OPTS, Where(ray="auto"))
    finally:
        _use_overlay(tmp_path / "shared.yaml", OVERLAY)
    assert [r["transfer"] for r in res.rows] == ["store", "store"]
    for p in inputs[:2]:
        assert_same_capture(tmp_path / "out" / p.stem, singles / p.stem)


def test_a_corrupt_input_fails_alone_with_its_error(tmp_path, overlay, local_ray, inputs, singles):
    bad = tmp_path / "broken.json"
    bad.write_text('{"format": "mocon-kp"')  # cut off
    res = capture_batch([inputs[0], bad], tmp_path / "out", OPTS, Where(ray="auto"))
    assert [r["status"] for r in res.rows] == ["done", "failed"]
    row = _summary(tmp_path / "out")["broken"]
    assert row["status"] == "failed" and "broken.json" in row["error"] and row["frames"] == ""
    assert_same_capture(tmp_path / "out" / inputs[0].stem, singles / inputs[0].stem)
    again = capture_batch([inputs[0], bad], tmp_path / "out", OPTS, Where(ray="auto"))
    assert again.computed == 1 and [r["status"] for r in again.rows] == ["done", "failed"]


def _kill_when_checkpointed(job: Path, killed: list[int]) -> None:
    """SIGKILL the process running ``job`` once its tracking has saved a checkpoint."""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        log, ckpt = job / "log.txt", job / "checkpoint" / "current.npz"
        if log.is_file() and ckpt.is_file():
            pid = int(log.read_text().split("pid ", 1)[1].split()[0])
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)
            return
        time.sleep(0.02)


def test_a_killed_worker_loses_nothing_after_a_rerun(tmp_path, overlay, local_ray, inputs):
    slow = replace(OPTS, num_samples=150)
    long = _keypoints(tmp_path, "walk", 36).rename(tmp_path / "long.json")
    batch = [inputs[0], long, inputs[1]]
    out = tmp_path / "out"
    killed: list[int] = []
    watcher = threading.Thread(target=_kill_when_checkpointed, args=(out / "long", killed))
    watcher.start()
    first = capture_batch(batch, out, slow, Where(ray="auto"))
    watcher.join()
    assert killed, "the long input finished before it could be killed"
    assert [r["status"] for r in first.rows] == ["done", "failed", "done"]
    assert "died" in _summary(out)["long"]["error"]
    assert (out / "long" / "checkpoint" / "current.npz").is_file()
    stamps = {n: (out / n / "physical.npz").stat().st_mtime_ns for n in ("walk", "run")}
    fitted = (out / "long" / "reference.npz").stat().st_mtime_ns
    second = capture_batch(batch, out, slow, Where(ray="auto"))
    assert second.computed == 1 and not second.failed
    assert {n: (out / n / "physical.npz").stat().st_mtime_ns for n in stamps} == stamps  # skipped
    assert (out / "long" / "reference.npz").stat().st_mtime_ns == fitted  # the fit was kept
    capture(long, tmp_path / "single", slow)
    assert_same_capture(out / "long", tmp_path / "single")


def test_cli_captures_a_folder_and_a_list_and_reports_failures(tmp_path, capsys):
    body = load_body_model("free")
    folder = tmp_path / "motions"
    folder.mkdir()
    for clip in ("walk", "run"):
        place_on_ground(load_deepmimic(clip, fps=30.0).slice(0, 6), body).save(folder / f"{clip}.npz")
    args = ["--sampler", "uniform", "-n", "24", "-k", "3", "--threads", "1", "--no-render", "--quiet"]
    assert main(["capture", str(folder), "-o", str(tmp_path / "a"), *args, "--workers", "1"]) == 0
    assert [r["status"] for r in _summary(tmp_path / "a").values()] == ["done", "done"]
    listing = tmp_path / "inputs.txt"
    listing.write_text("# two motions and a missing file\nmotions/walk.npz\nmotions/run.npz\nnope.mp4\n")
    assert main(["capture", str(listing), "-o", str(tmp_path / "b"), *args, "--workers", "2"]) == 2
    assert "1 of 3 inputs failed" in capsys.readouterr().err
    rows = _summary(tmp_path / "b")
    assert [r["status"] for r in rows.values()] == ["done", "done", "failed"]
    assert "nope.mp4: no such file" in rows["nope"]["error"]
    assert_same_capture(tmp_path / "a" / "walk", tmp_path / "b" / "walk")
