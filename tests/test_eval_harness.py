"""``mocon eval``: the embedded benchmark at CI size, resuming, errors, and a real-dataset layout."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from mocon.cli import main
from mocon.errors import MoconError
from mocon.eval.harness import COLUMNS, METHODS, EvalOptions, eval_dataset, parse_methods

ROWS = [METHODS[m].row for m in ("kinematic", "uniform", "full")]


def test_cli_eval_embedded_ci_table_csv_and_resume(tmp_path: Path, capsys) -> None:
    out = tmp_path / "eval"
    argv = [
        "eval",
        "embedded",
        "--size",
        "ci",
        "--methods",
        "kinematic,uniform,full",
        "-o",
        str(out),
        "--quiet",
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    header = next(line for line in text.splitlines() if line.startswith("| Method |"))
    assert [c.strip() for c in header.strip("|").split("|")][1:-1] == [t for _, t in COLUMNS]
    for row in ROWS:
        assert any(line.startswith(f"| {row} |") for line in text.splitlines()), row
    assert "computed 6 result(s)" in text

    rows = list(csv.DictReader(io.StringIO((out / "table.csv").read_text())))
    assert [r["method"] for r in rows] == ROWS
    for r in rows:
        for key in ("mpjpe", "pa_mpjpe", "e_s", "sigma_s", "e_fz", "s_per_frame"):
            v = float(r[key])
            assert np.isfinite(v) and v >= 0, (r["method"], key)
        assert 0.0 < float(r["mpjpe"]) < 500.0
        assert int(r["cases"]) == 2
        assert 0.0 <= float(r["foot_skating"]) <= 1.0 and 0.0 <= float(r["gt_skating"]) <= 1.0
        assert 0.0 < float(r["scored"]) <= 1.0
    assert float(rows[0]["scored"]) == 1.0  # the kinematic fit has every frame
    assert rows[0]["success"] == ""  # the kinematic reference is not tracked
    assert 0.0 <= float(rows[1]["success"]) <= 1.0 and 0.0 <= float(rows[2]["success"]) <= 1.0

    results = sorted(out.glob("*/*.json"))
    per_method = [p for p in results if p.stem in ("kinematic", "uniform", "full")]
    assert len(per_method) == 6
    fit_files = sorted(out.glob("*/fit.npz"))
    assert len(fit_files) == 2  # one fit per case, shared by the three methods
    stamps = {p: p.stat().st_mtime_ns for p in [*per_method, *fit_files]}
    assert main(argv) == 0
    again = capsys.readouterr().out
    assert "computed 0 result(s)" in again
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    assert [r["method"] for r in csv.DictReader(io.StringIO((out / "table.csv").read_text()))] == ROWS


def test_unknown_method_or_dataset_is_a_clear_error(tmp_path: Path, capsys) -> None:
    with pytest.raises(MoconError, match="unknown method.*bogus.*known: kinematic"):
        parse_methods("kinematic,bogus")
    assert main(["eval", "embedded", "--methods", "bogus", "-o", str(tmp_path)]) == 2
    assert "unknown method(s) bogus" in capsys.readouterr().err
    assert main(["eval", "nosuchset", "--methods", "full", "-o", str(tmp_path), "--root", str(tmp_path)]) == 2
    assert "unknown dataset 'nosuchset'" in capsys.readouterr().err
    with pytest.raises(MoconError, match="needs --root"):
        eval_dataset("h36m", "full", tmp_path)
    with pytest.raises(MoconError, match="unknown size"):
        eval_dataset("embedded", "full", tmp_path, opts=EvalOptions(size="huge"))


def test_kl_only_without_weights_is_reported_unavailable(tmp_path: Path) -> None:
    rep = eval_dataset("embedded", "kl-only", tmp_path, opts=EvalOptions(kl_prior=tmp_path / "none.pt"))
    row = rep.tables["flat"][METHODS["kl-only"].row]
    assert "mpjpe" not in row and "no such file" in row["note"]
    assert "no such file" in rep.markdown and rep.computed == 0


def _write_amass_walk(path: Path, frames: int = 14) -> None:
    """A real DeepMimic walk written as an AMASS clip (SMPL-H poses, 156 values a frame)."""
    from mocon.body import load_body_model
    from mocon.formats.deepmimic import load_deepmimic
    from mocon.kinematic.synthetic import place_on_ground

    m = place_on_ground(load_deepmimic("walk", fps=30.0), load_body_model("free")).slice(0, frames)
    poses = np.zeros((frames, 156))
    poses[:, :66] = m.poses.reshape(frames, -1)[:, :66]
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, poses=poses, trans=m.trans, betas=np.zeros(16), mocap_framerate=np.array(30.0),
             gender=np.array("neutral"), dmpls=np.zeros((frames, 8)))  # fmt: skip


def test_rows_say_how_many_frames_they_are_scored_on_and_weigh_by_them() -> None:
    """A track that falls halfway is scored over the frames before its fall: the row says so (Frames),
    and its cases' errors (skating included) are weighted by the frames each was scored on."""
    from mocon.eval.harness import aggregate, to_markdown

    def result(case: str, frames: int, mpjpe: float, skating: float) -> dict:
        return {"case": case, "group": "g", "method": "uniform", "frames": frames, "case_frames": 40,
                "mpjpe": mpjpe, "pa_mpjpe": mpjpe, "e_s": 1.0, "sigma_s": 1.0, "e_fz": 1.0,
                "foot_skating": skating, "gt_skating": 0.1, "success": float(frames == 40), "trials": 1,
                "fit_seconds": 1.0, "track_seconds": 1.0}  # fmt: skip

    row = aggregate([result("a", 40, 50.0, 0.9), result("b", 10, 100.0, 0.4)], [METHODS["uniform"]])["g"]
    row = row[METHODS["uniform"].row]
    assert row["scored"] == pytest.approx(50 / 80)
    assert row["mpjpe"] == pytest.approx((40 * 50 + 10 * 100) / 50)
    assert row["foot_skating"] == pytest.approx((40 * 0.9 + 10 * 0.4) / 50)
    assert row["gt_skating"] == pytest.approx(0.1) and row["success"] == 0.5
    table = to_markdown({"g": {METHODS["uniform"].row: row}}, "t")
    assert "| 0.80 | 0.10 | 50% | 62% |" in table


def test_real_dataset_layout_is_fitted_tracked_and_compared(tmp_path: Path) -> None:
    root = tmp_path / "amass"
    _write_amass_walk(root / "CMU" / "01" / "01_01_poses.npz")
    out = tmp_path / "eval"
    rep = eval_dataset("amass", "kinematic,gt-reference,full", out, root=root, opts=EvalOptions(size="ci"))
    assert rep.computed == 3
    by = {r["method"]: r for r in rep.results}
    assert set(by) == {"kinematic", "gt-reference", "full"}
    for r in by.values():
        assert r["case"] == "CMU/01/01_01_poses" and 1 <= r["frames"] <= 12  # a fall ends the motion
        assert r["notes"]["observation"] == "virtual"  # AMASS has no images: a virtual camera sees it
        assert 0.0 <= r["mpjpe"] < 500.0 and r["e_fz"] is not None
    assert by["kinematic"]["frames"] == 12
    assert by["gt-reference"]["fit_seconds"] == 0.0  # the ground truth is tracked: no fit
    assert by["kinematic"]["fit_seconds"] == by["full"]["fit_seconds"] > 0  # one fit, shared
    # the same prior tracking the ground-truth reference lands nearer the truth than tracking the fit
    # (measured at this size: MPJPE 117 against 168 mm; the kinematic fit itself 81)
    assert by["gt-reference"]["mpjpe"] < by["full"]["mpjpe"]
    table = rep.tables["amass"]
    assert list(table) == [METHODS[m].row for m in ("kinematic", "gt-reference", "full")]
    saved = json.loads((out / "CMU_01_01_01_poses" / "full.json").read_text())
    assert saved["mpjpe"] == pytest.approx(by["full"]["mpjpe"])
