"""The evaluation harness behind ``mocon eval``: the layout of the paper's Tables 1-3 and its ablation.

Every method runs on every case (:class:`mocon.eval.embedded.EvalCase`): the 2D keypoints are fitted by
the 4-stage kinematic fit (:func:`mocon.kinematic.fit.fit`, interaction term on the case's scene), the
reference is tracked by the beam tracker with the method's sampler, and the physical motion's joints are
compared with the ground truth on the joints the sequence maps (:meth:`Sequence.pair_smpl`).

Methods (:data:`METHODS`; id -> row of the table):

=================  ==========================  =====================================================
``kinematic``      Kinematic                   the fitted reference itself, no simulation
``kl-only``        w/o two-branch              prior weights of the KL pre-training only
``uniform``        w/ Uniform Dist.            uniform sampling (Liu et al. 2010)
``no-interaction`` w/o Inter. Cons.            prior, on a fit without the interaction term
``gaussian``       w/ Gaussian CMA             Gaussian sampling
``cmaes``          SamCon (CMA-ES)             CMA-ES per frame (Liu et al. 2015)
``no-reproj``      w/o image-level loss        prior with the reprojection weight 0
``gt-reference``   w/ GT reference             prior on the ground-truth reference motion
``full``           Neural MoCon                prior on the fitted reference
=================  ==========================  =====================================================

Columns: MPJPE, PA-MPJPE, e_S, sigma_S, e_fz (mm, :mod:`mocon.eval.metrics`), foot skating (share of
the motion's foot-contact frame pairs in which a foot slides, :func:`mocon.eval.metrics.foot_skating`)
beside the ground truth's own over the same frames, success rate (share of tracking trials that reached
the last frame without a fall), frames (the share of the cases' frames the row is scored on: a track
that falls ends there, so its errors are over the frames before the fall only) and seconds per frame of
what the method cost (its fit plus its tracking; a fit shared by several methods is computed once and its
cost counted in each). Rows are frame-weighted means over the cases.

Output folder (resumable): ``<case>/fit.npz`` / ``fit_nointer.npz`` (+ ``.json`` with its cost), the
kinematic fits shared across methods; ``<case>/<method>.json``, each (case, method) result written
atomically (a rerun loads it instead of recomputing); ``<case>/<method>_track/`` the tracking checkpoint;
``table.md``, ``table.csv`` (one row per method and group) and ``results.csv`` (one row per case and
method); ``<case>/log.txt`` the case's own progress. Each case (all its methods) is one job of
:mod:`mocon.distribute` (this process, local worker processes or Ray tasks); a case that fails is left
out of the tables and named in :attr:`EvalReport.failed`, the others go on.
"""

from __future__ import annotations

import csv
import io
import json
import re
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from mocon.distribute import DONE, Job, Outcome, Where, run_jobs
from mocon.errors import MoconError
from mocon.eval.embedded import EvalCase
from mocon.fileio import atomic_path
from mocon.motion import Motion


@dataclass(frozen=True)
class Method:
    id: str
    row: str
    sampler: str | None  # "prior", "uniform", "gaussian", "cmaes"; None: no tracking
    reference: str = "fit"  # "fit", "fit-nointer" or "gt"
    reproj: bool = True
    prior: str = "two-branch"  # "two-branch" (the shipped weights) or "kl"


METHODS: dict[str, Method] = {m.id: m for m in (
    Method("kinematic", "Kinematic", None),
    Method("kl-only", "w/o two-branch", "prior", prior="kl"),
    Method("uniform", "w/ Uniform Dist. (Liu 2010)", "uniform"),
    Method("no-interaction", "w/o Inter. Cons.", "prior", reference="fit-nointer"),
    Method("gaussian", "w/ Gaussian CMA", "gaussian"),
    Method("cmaes", "SamCon (CMA-ES, Liu 2015)", "cmaes"),
    Method("no-reproj", "w/o image-level loss", "prior", reproj=False),
    Method("gt-reference", "w/ GT reference", "prior", reference="gt"),
    Method("full", "Neural MoCon", "prior"),
)}  # fmt: skip
COLUMNS: tuple[tuple[str, str], ...] = (
    ("mpjpe", "MPJPE"), ("pa_mpjpe", "PA-MPJPE"), ("e_s", "e_S"), ("sigma_s", "sigma_S"), ("e_fz", "e_fz"),
    ("foot_skating", "Skating"), ("gt_skating", "Skating (GT)"), ("success", "Success"), ("scored", "Frames"),
    ("s_per_frame", "s/frame"),
)  # fmt: skip
WEIGHTED = ("mpjpe", "pa_mpjpe", "e_s", "sigma_s", "e_fz", "foot_skating", "gt_skating")  # frame-weighted


@dataclass(frozen=True)
class Size:
    """How big a run is: frames are the cases' business; these are the search and fit settings."""

    num_samples: int
    num_saved: int
    fit_iterations_scale: float
    sdf_resolution: int
    trials: int = 1


SIZES = {
    "ci": Size(num_samples=32, num_saved=4, fit_iterations_scale=0.1, sdf_resolution=32),
    "full": Size(num_samples=1000, num_saved=20, fit_iterations_scale=1.0, sdf_resolution=256),
    # the full cases with a fifth of the samples, half the beam and half the fit's iterations
    "medium": Size(num_samples=200, num_saved=10, fit_iterations_scale=0.5, sdf_resolution=128),
}


@dataclass
class EvalOptions:
    size: str = "ci"
    prior: Path | None = None  # two-branch prior weights (default: shipped)
    kl_prior: Path | None = None  # KL-only weights (default: shipped prior/data/prior_kl.pt if any)
    trials: int | None = None
    seed: int = 0
    threads: int = 2
    progress: bool = False  # the bar over the cases (each case's own progress goes to its log)
    settings: Size | None = None  # overrides SIZES[size]

    def resolved(self) -> Size:
        if self.settings is not None:
            s = self.settings
        elif self.size in SIZES:
            s = SIZES[self.size]
        else:
            raise MoconError(f"unknown size {self.size!r}; choose {' or '.join(SIZES)}")
        return replace(s, trials=self.trials) if self.trials else s


@dataclass
class EvalReport:
    results: list[dict[str, Any]]  # one per (case, method)
    tables: dict[str, dict[str, dict[str, Any]]]  # group -> row name -> column -> value (or "note")
    markdown: str
    csv: str
    computed: int  # (case, method) results computed in this run (the rest were loaded)
    files: dict[str, Path] = field(default_factory=dict)
    failed: dict[str, str] = field(default_factory=dict)  # case -> error of the cases that failed


def parse_methods(spec: str | Iterable[str]) -> list[Method]:
    """Methods from ``"a,b,c"`` (or a list; ``"all"`` for every one), in the table's order."""
    ids = [s.strip() for s in (spec.split(",") if isinstance(spec, str) else spec) if s.strip()]
    if ids == ["all"]:
        return list(METHODS.values())
    unknown = [i for i in ids if i not in METHODS]
    if unknown or not ids:
        raise MoconError(
            f"unknown method(s) {', '.join(unknown) or '(none given)'}; known: {', '.join(METHODS)}"
        )
    return [m for m in METHODS.values() if m.id in ids]


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_") or "case"


def kl_weights(opts: EvalOptions) -> tuple[Path | None, str]:
    """(KL-only prior weights, or None with the reason they are unavailable)."""
    if opts.kl_prior is not None:
        p = Path(opts.kl_prior)
        return (p, "") if p.is_file() else (None, f"{p}: no such file")
    from importlib import resources

    p = Path(str(resources.files("mocon.prior").joinpath("data/prior_kl.pt")))
    if p.is_file():
        return p, ""
    return None, ("unavailable: the prior package ships no KL-only weights (mocon/prior/data/prior_kl.pt); "
                  "train them with `mocon prior-train --stage kl` and pass --kl-prior")  # fmt: skip


# ------------------------------------------------------------------------------------------ pieces
def _body():
    from mocon.body import load_body_model

    return load_body_model("free")


def _fit_reference(case: EvalCase, directory: Path, interaction: bool, size: Size, progress: bool):
    """The case's kinematic fit, cached in ``directory`` (shared by the methods that use it)."""
    from mocon.kinematic.fit import FitConfig, fit
    from mocon.kinematic.scene import plane_mesh, terrain_mesh

    stem = "fit" if interaction else "fit_nointer"
    path, info_path = directory / f"{stem}.npz", directory / f"{stem}.json"
    if path.is_file() and info_path.is_file():
        return Motion.load(path), float(json.loads(info_path.read_text())["seconds"])
    seq = case.sequence
    if case.scene is not None:
        scene = case.scene
    elif case.terrain is not None:
        scene = terrain_mesh(case.terrain)
    else:
        scene = plane_mesh(0.0)
    cfg = FitConfig.default(iterations_scale=size.fit_iterations_scale, sdf_resolution=size.sdf_resolution)
    t0 = time.perf_counter()
    res = fit(seq.keypoints, seq.camera, _body(), fps=seq.fps, scene=scene, config=cfg, progress=progress,
              interaction=interaction)  # fmt: skip
    seconds = time.perf_counter() - t0
    res.motion.source = seq.name
    res.motion.save(path)
    with atomic_path(info_path) as tmp:
        tmp.write_text(json.dumps({"seconds": seconds, "frames": seq.num_frames, "interaction": interaction}))
    return res.motion, seconds


def _sampler(method: Method, opts: EvalOptions):
    from mocon.prior.sampler import sampler_named

    weights = kl_weights(opts)[0] if method.prior == "kl" else opts.prior
    return sampler_named(method.sampler, weights, fitted=method.reference != "gt")


def _track(case: EvalCase, method: Method, reference: Motion, directory: Path, size: Size, opts: EvalOptions):
    from mocon.control.dynamics import SimDynamics
    from mocon.control.tracker import Keypoints2D, Tracker, TrackSettings
    from mocon.pipeline.tracking import run_tracking

    seq = case.sequence
    body = _body()
    n = min(reference.num_frames, seq.num_frames)
    reference = reference.slice(0, n)
    kp = Keypoints2D(seq.keypoints[:n, :, :2], seq.keypoints[:n, :, 2])
    # a fitted reference is low-passed and tracked with the `fitted` settings as `mocon capture` does
    # it; the ground truth is tracked as given
    settings = TrackSettings.from_config(fitted=method.reference != "gt", num_samples=size.num_samples,
                                         num_saved=size.num_saved)  # fmt: skip
    if not method.reproj:
        settings.weights = {**settings.weights, "reproj": 0.0}
    meta = {"case": seq.name, "method": method.id, "n": size.num_samples, "k": size.num_saved,
            "trials": size.trials, "seed": opts.seed}  # fmt: skip
    dyn = SimDynamics.create(
        body, reference.shape, terrain=case.terrain, nthread=opts.threads, keypoints=True
    )
    try:
        tracker = Tracker(dyn, _sampler(method, opts), settings, camera=seq.camera)
        result = run_tracking(tracker, reference, kp, directory, meta, size.trials, opts.seed,
                              progress=opts.progress)  # fmt: skip
    finally:
        dyn.close()
    return result


def joints24(motion: Motion) -> np.ndarray:
    from mocon.kinematic.synthetic import pose

    return pose(motion, _body()).joints.numpy()


def accuracy(case: EvalCase, pred24: np.ndarray) -> dict[str, float | None]:
    """MPJPE, PA-MPJPE, e_S, sigma_S, e_fz (mm) of (T', 24, 3) predicted joints on the mapped joints,
    the foot skating of the prediction (share of its foot-contact frame pairs with sliding feet, on its
    own 24 joints) and of the ground truth over the same frames, when it maps both feet."""
    from mocon.body.skeleton import FEET
    from mocon.eval.metrics import (
        flat_ground,
        foot_height_error,
        foot_skating,
        mpjpe,
        pa_mpjpe,
        smoothness_error,
    )
    from mocon.sim.terrain import ground_height

    seq = case.sequence
    n = min(len(pred24), seq.num_frames)
    d, s = seq.smpl_pairs()
    if len(s) == 0:
        raise MoconError(f"{seq.name}: no ground-truth joint maps to the SMPL tree")
    pred, gt = np.asarray(pred24)[:n][:, s], seq.joints[:n][:, d]
    out: dict[str, float | None] = {
        "mpjpe": mpjpe(pred, gt, root=0 if s[0] == 0 else None),
        "pa_mpjpe": pa_mpjpe(pred, gt),
        "e_s": None, "sigma_s": None, "e_fz": None, "foot_skating": None, "gt_skating": None,
    }  # fmt: skip
    # a foot is on the ground relative to the case's terrain (the stairs' treads), not to z = 0
    ground = flat_ground if case.terrain is None else ground_height(case.terrain)
    if n >= 2:
        out["e_s"], out["sigma_s"] = smoothness_error(pred, gt)
        out["foot_skating"] = foot_skating(np.asarray(pred24)[:n], seq.fps, ground=ground)
    feet = [i for i, j in enumerate(s) if j in FEET]
    if feet:
        out["e_fz"] = foot_height_error(pred, gt, feet)
    column = {j: i for i, j in enumerate(s)}
    if n >= 2 and all(f in column for f in FEET):
        out["gt_skating"] = foot_skating(gt, seq.fps, feet=[column[f] for f in FEET], ground=ground)
    out["frames"] = n
    return out


def run_case(
    case: EvalCase, method: Method, directory: Path, opts: EvalOptions
) -> tuple[dict[str, Any], bool]:
    """One (case, method) result, loaded from ``directory/<method>.json`` (``directory``: the case's
    folder) when it is there. Returns (result, computed now)."""
    size = opts.resolved()
    path = directory / f"{method.id}.json"
    if path.is_file():
        return json.loads(path.read_text()), False
    directory.mkdir(parents=True, exist_ok=True)
    res: dict[str, Any] = {"case": case.name, "group": case.group, "method": method.id, "row": method.row,
                           "dataset": case.sequence.dataset, "notes": case.notes}  # fmt: skip
    unavailable = None
    if method.prior == "kl" and kl_weights(opts)[0] is None:
        unavailable = kl_weights(opts)[1]
    elif method.reference == "gt" and case.truth is None:
        unavailable = "unavailable: the sequence has no ground-truth body-model motion to track"
    if unavailable:
        res["unavailable"] = unavailable  # not saved: it may become available (weights trained later)
        return res, True
    fit_s = 0.0
    if method.reference == "gt":
        reference = case.truth
    else:
        reference, fit_s = _fit_reference(case, directory, method.reference == "fit", size, opts.progress)
    frames = min(reference.num_frames, case.sequence.num_frames)
    track_s, success, trials = 0.0, None, 0
    if method.sampler is None:
        pred = joints24(reference.resample(30.0) if reference.fps != 30.0 else reference)
    else:
        t0 = time.perf_counter()
        result = _track(case, method, reference, directory / f"{method.id}_track", size, opts)
        track_s = time.perf_counter() - t0
        pred = joints24(result.motion)
        success, trials = result.success_rate, len(result.trials)
        res["frames_tracked"] = [t.frames_done for t in result.trials]
    res.update(accuracy(case, pred))
    res.update({"success": success, "trials": trials, "fit_seconds": fit_s, "track_seconds": track_s,
                "s_per_frame": (fit_s + track_s) / max(frames, 1), "case_frames": frames,
                "frames": res.get("frames", frames),
                "settings": {"n": size.num_samples, "k": size.num_saved, "trials": size.trials,
                             "fit_iterations_scale": size.fit_iterations_scale}})  # fmt: skip
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(res, indent=2) + "\n")
    return res, True


# ------------------------------------------------------------------------------------------ tables
def aggregate(results: list[dict[str, Any]], methods: list[Method]) -> dict[str, dict[str, dict[str, Any]]]:
    """group -> row -> column -> value: frame-weighted means over the cases; 'all' when several groups."""
    groups = sorted({r["group"] for r in results})
    if len(groups) > 1:
        groups.append("all")
    tables: dict[str, dict[str, dict[str, Any]]] = {}
    for g in groups:
        rows: dict[str, dict[str, Any]] = {}
        for m in methods:
            rs = [r for r in results if r["method"] == m.id and (g == "all" or r["group"] == g)]
            done = [r for r in rs if "unavailable" not in r]
            if not done:
                rows[m.row] = {"note": rs[0]["unavailable"] if rs else "no cases"}
                continue
            w = np.array([r["frames"] for r in done], dtype=float)
            row: dict[str, Any] = {}
            for key in WEIGHTED:
                vals = [(r[key], wi) for r, wi in zip(done, w, strict=True) if r.get(key) is not None]
                row[key] = (
                    float(np.average([v for v, _ in vals], weights=[x for _, x in vals])) if vals else None
                )
            tr = [(r["success"], r["trials"]) for r in done if r.get("success") is not None]
            row["success"] = float(sum(s * t for s, t in tr) / sum(t for _, t in tr)) if tr else None
            cost_frames = sum(r.get("case_frames", r["frames"]) for r in done)  # a fall still cost them
            row["scored"] = float(w.sum() / cost_frames)  # the rows are means over these frames only
            row["s_per_frame"] = float(sum(r["fit_seconds"] + r["track_seconds"] for r in done) / cost_frames)
            row["cases"] = len(done)
            if len(done) < len(rs):
                first = next(r["unavailable"] for r in rs if "unavailable" in r)
                row["note"] = f"{len(rs) - len(done)} case(s) unavailable: {first}"
            rows[m.row] = row
        tables[g] = rows
    return tables


def _fmt(key: str, v: Any) -> str:
    if v is None:
        return "–"
    if key in ("success", "scored"):
        return f"{100 * v:.0f}%"
    if key in ("foot_skating", "gt_skating", "s_per_frame"):
        return f"{v:.2f}"
    return f"{v:.1f}"


def to_markdown(tables: dict[str, dict[str, dict[str, Any]]], title: str) -> str:
    lines = []
    for g, rows in tables.items():
        lines += [f"### {title}: {g}", "", "| Method | " + " | ".join(t for _, t in COLUMNS) + " | Notes |",
                  "|---|" + "---:|" * len(COLUMNS) + "---|"]  # fmt: skip
        for name, row in rows.items():
            if "mpjpe" not in row:
                lines.append(f"| {name} | " + " | ".join("–" for _ in COLUMNS) + f" | {row['note']} |")
                continue
            cells = " | ".join(_fmt(k, row.get(k)) for k, _ in COLUMNS)
            lines.append(f"| {name} | {cells} | {row.get('note', '')} |")
        lines.append("")
    return "\n".join(lines)


def to_csv(tables: dict[str, dict[str, dict[str, Any]]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["group", "method", *[k for k, _ in COLUMNS], "cases", "note"])
    for g, rows in tables.items():
        for name, row in rows.items():
            vals = ["" if row.get(k) is None else f"{row[k]:.6g}" for k, _ in COLUMNS]
            w.writerow([g, name, *vals, row.get("cases", 0), row.get("note", "")])
    return buf.getvalue()


def results_csv(results: list[dict[str, Any]]) -> str:
    keys = ["case", "group", "method", "frames", *[k for k, _ in COLUMNS], "trials", "fit_seconds",
            "track_seconds", "unavailable"]  # fmt: skip
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(keys)
    for r in results:
        w.writerow(
            ["" if r.get(k) is None else (f"{r[k]:.6g}" if isinstance(r[k], float) else r[k]) for k in keys]
        )
    return buf.getvalue()


def case_job(
    case: EvalCase, methods: list[Method], opts: EvalOptions, *, out: Path
) -> list[tuple[dict[str, Any], bool]]:
    """Every method on one case into its folder ``out`` (the job of one case)."""
    return [run_case(case, m, out, opts) for m in methods]


def evaluate(
    cases: list[EvalCase],
    methods: list[Method],
    out_dir: str | Path,
    opts: EvalOptions | None = None,
    title: str = "evaluation",
    log: Callable[[str], None] | None = None,
    where: Where | None = None,
) -> EvalReport:
    """Run every method on every case into ``out_dir`` (resumable), the cases ``where`` says (default:
    one after the other here), and write the tables."""
    opts = opts or EvalOptions()
    opts.resolved()
    out = Path(out_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    job_opts = replace(opts, progress=True)  # a case's stage bars go to its log
    jobs = [Job(_safe(c.name), case_job, (c, methods, job_opts), {"out": out / _safe(c.name)},
                outputs=("out",), log=("out", "log.txt"), cpus=opts.threads) for c in cases]  # fmt: skip

    def logged(job: Job, outcome: Outcome) -> None:
        if log is None:
            return
        if outcome.status != DONE:
            log(f"{job.name}: failed: {outcome.error}")
            return
        for r, fresh in outcome.value:
            log(f"{r['case']} {r['method']}: {r.get('unavailable') or ('computed' if fresh else 'resumed')}")

    outcomes = run_jobs(jobs, where or Where(), out, logged, desc="eval cases", progress=opts.progress)
    done = [pair for o in outcomes if o.status == DONE for pair in o.value]
    results = [r for r, _ in done]
    computed = sum(int(fresh and "unavailable" not in r) for r, fresh in done)
    failed = {c.name: o.error for c, o in zip(cases, outcomes, strict=True) if o.status != DONE}
    tables = aggregate(results, methods)
    md, table_csv = to_markdown(tables, title), to_csv(tables)
    files = {"markdown": out / "table.md", "csv": out / "table.csv", "results": out / "results.csv"}
    for key, text in (("markdown", md), ("csv", table_csv), ("results", results_csv(results))):
        with atomic_path(files[key]) as tmp:
            tmp.write_text(text)
    return EvalReport(results, tables, md, table_csv, computed, files, failed)


def eval_dataset(
    dataset: str,
    methods: str | Iterable[str],
    out_dir: str | Path,
    root: str | Path | None = None,
    opts: EvalOptions | None = None,
    log: Callable[[str], None] | None = None,
    where: Where | None = None,
    **dataset_options: Any,
) -> EvalReport:
    """``mocon eval``: the cases of ``dataset`` ('embedded' or a benchmark under ``root``) x ``methods``."""
    from mocon.eval.embedded import dataset_cases, embedded_cases

    opts = opts or EvalOptions()
    ms = parse_methods(methods)
    opts.resolved()
    if dataset.lower() == "embedded":
        cases = embedded_cases(opts.size, seed=opts.seed)
    else:
        from mocon.eval.datasets import ALIASES, LOADERS

        if ALIASES.get(dataset.lower(), dataset.lower()) not in LOADERS:
            raise MoconError(f"unknown dataset {dataset!r}; known: embedded, {', '.join(LOADERS)}")
        if root is None:
            raise MoconError(f"dataset {dataset!r} needs --root (the folder holding its files)")
        cases = dataset_cases(dataset, root, opts.size, seed=opts.seed, **dataset_options)
    return evaluate(cases, ms, out_dir, opts, title=f"{dataset} ({opts.size})", log=log, where=where)
