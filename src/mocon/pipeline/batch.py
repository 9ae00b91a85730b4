"""``mocon capture`` over many inputs: several paths, a folder of inputs or a text file listing them.

Each input is captured by :func:`mocon.pipeline.capture.capture` into ``OUT/<input name>/`` (the file's
name without its suffix) exactly as one input is, as one job of :mod:`mocon.distribute` (this process,
local worker processes or Ray tasks). Besides its outputs each input's folder holds ``log.txt`` (the
job's own progress and, on failure, its traceback) and ``status.json`` (status, error, frames, success
rate, the reset frames, the physical motion's metrics, seconds, host, the options it ran with).
``OUT/summary.csv`` has one row per input and ``OUT/index.html`` links the inputs' reports; both are
rewritten as inputs finish.

A rerun skips the inputs whose ``status.json`` says done with the same options; the others (failed,
interrupted, killed) run again and resume from what their folder holds (the reference, the finished
trials, the running trial's checkpoint). An input that fails does not stop the others.
"""

from __future__ import annotations

import csv
import io
import json
import re
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from mocon.distribute import DONE, Job, Outcome, Where, run_jobs
from mocon.errors import MoconError
from mocon.fileio import atomic_path
from mocon.pipeline.capture import KEYPOINT_SUFFIXES, MOTION_SUFFIXES, VIDEO_SUFFIXES, CaptureOptions, capture

LIST_SUFFIX = ".txt"  # a text file of input paths, one a line ('#' starts a comment)
INPUT_SUFFIXES = VIDEO_SUFFIXES + MOTION_SUFFIXES + KEYPOINT_SUFFIXES
STATUS, LOG, SUMMARY, INDEX = "status.json", "log.txt", "summary.csv", "index.html"
PHYSICAL_ROW = "physical (ours)"


@dataclass
class BatchResult:
    rows: list[dict[str, Any]]  # one per input, in input order (status.json's fields plus name)
    computed: int  # inputs run in this call (the rest were finished before)
    files: dict[str, Path]

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["status"] != DONE]


def _is_openpose_folder(path: Path) -> bool:
    return path.is_dir() and any(path.glob("*_keypoints.json"))


def _listed(path: Path) -> list[Path]:
    lines = [ln.split("#", 1)[0].strip() for ln in path.read_text().splitlines()]
    return [(path.parent / ln) for ln in lines if ln]


def _folder(path: Path) -> list[Path]:
    found = sorted(p for p in path.iterdir() if (p.is_file() and p.suffix.lower() in INPUT_SUFFIXES)
                   or _is_openpose_folder(p))  # fmt: skip
    if not found:
        raise MoconError(f"{path}: no videos, keypoint files or motions inside ({', '.join(INPUT_SUFFIXES)})")
    return found


def is_batch(sources: Sequence[Path]) -> bool:
    """Whether ``sources`` is a batch (several paths, a folder of inputs or a list) rather than one input."""
    if len(sources) != 1:
        return True
    s = sources[0]
    return s.suffix.lower() == LIST_SUFFIX or (s.is_dir() and not _is_openpose_folder(s))


def expand_inputs(sources: Sequence[Path]) -> list[Path]:
    """The inputs of ``sources``: paths as they are, a folder's inputs, a list file's lines (relative to
    the list's folder); a missing path is kept, it fails as that input's error."""
    out: list[Path] = []
    for s in map(Path, sources):
        if s.suffix.lower() == LIST_SUFFIX:
            if not s.is_file():
                raise MoconError(f"{s}: no such list of inputs")
            out += _listed(s)
        elif s.is_dir() and not _is_openpose_folder(s):
            out += _folder(s)
        else:
            out.append(s)
    if not out:
        raise MoconError("no inputs given")
    return out


def input_name(path: Path) -> str:
    """The name of an input's output folder: its file name without suffix, made safe for a path."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", path.stem if path.suffix else path.name).strip("_") or "input"


def options_key(opts: CaptureOptions) -> dict[str, Any]:
    """The options that decide an input's results (progress aside), as JSON values."""
    d = {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(opts).items() if k != "progress"}
    return json.loads(json.dumps(d))


def capture_job(
    opts: CaptureOptions, *, source: Path, out: Path, camera: Path | None = None
) -> dict[str, Any]:
    """One input's capture (the job's function): frames, success rate, resets (the frames at which the
    track went on from the reference) and the physical motion's metrics."""
    res = capture(source, out, replace(opts, camera=camera))
    return {"frames": res.physical.num_frames, "success": res.success_rate, "resets": res.resets,
            "metrics": res.metrics[PHYSICAL_ROW]}  # fmt: skip


def _status(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads((path / STATUS).read_text())
    except (OSError, ValueError):
        return None


def _record(name: str, source: Path, outcome: Outcome, opts: CaptureOptions) -> dict[str, Any]:
    value = outcome.value or {}
    return {"name": name, "input": str(source), "status": outcome.status, "error": outcome.error,
            "frames": value.get("frames"), "success": value.get("success"), "resets": value.get("resets"),
            "metrics": value.get("metrics", {}), "seconds": round(outcome.seconds, 3), "host": outcome.host,
            "transfer": outcome.transfer, "options": options_key(opts)}  # fmt: skip


def summary_csv(rows: Sequence[dict[str, Any]]) -> str:
    """``summary.csv``: name, input, status, frames, success, resets (their number), the metrics (union,
    in first-seen order), seconds, host, error."""
    metrics: list[str] = []
    for r in rows:
        metrics += [k for k in r.get("metrics") or {} if k not in metrics]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    head = ["name", "input", "status", "frames", "success", "resets", *metrics, "seconds", "host", "error"]
    w.writerow(head)
    for r in rows:
        m = r.get("metrics") or {}
        resets = None if r.get("resets") is None else len(r["resets"])
        cells = [r["name"], r["input"], r["status"], r.get("frames"), r.get("success"), resets,
                 *[m.get(k) for k in metrics], r.get("seconds"), r.get("host"), r.get("error")]  # fmt: skip
        w.writerow(["" if c is None else (f"{c:.6g}" if isinstance(c, float) else c) for c in cells])
    return buf.getvalue()


def _write_tables(out: Path, rows: Sequence[dict[str, Any]]) -> dict[str, Path]:
    from mocon.viz.report import write_index

    files = {"summary": out / SUMMARY}
    with atomic_path(files["summary"]) as tmp:
        tmp.write_text(summary_csv(rows))
    files["index"] = write_index(out, rows, INDEX)
    return files


def capture_batch(
    sources: Sequence[str | Path],
    out_dir: str | Path,
    opts: CaptureOptions | None = None,
    where: Where | None = None,
) -> BatchResult:
    """Capture every input of ``sources`` into ``out_dir/<name>/`` (resumable; module docstring)."""
    opts = opts or CaptureOptions()
    job_opts = replace(opts, camera=None, progress=True)  # a job's progress goes to its log
    out = Path(out_dir).resolve()
    inputs = [p.resolve() for p in expand_inputs([Path(s) for s in sources])]
    names = [input_name(p) for p in inputs]
    clash = sorted({n for n in names if names.count(n) > 1})
    if clash:
        same = [str(p) for p, n in zip(inputs, names, strict=True) if n in clash]
        raise MoconError(f"inputs with the same name {', '.join(clash)}: {', '.join(same)}; rename one")
    camera = None if opts.camera is None else Path(opts.camera).resolve()
    opts = replace(opts, camera=camera)
    key = options_key(opts)
    rows: dict[str, dict[str, Any]] = {}
    jobs = []
    for src, name in zip(inputs, names, strict=True):
        old = _status(out / name)
        if old is not None and old.get("status") == DONE and old.get("options") == key:
            rows[name] = old
            continue
        paths = {"source": src, "out": out / name} | ({} if camera is None else {"camera": camera})
        jobs.append(Job(name, capture_job, (job_opts,), paths, outputs=("out",),
                        log=("out", LOG), cpus=opts.threads))  # fmt: skip
    by_name = dict(zip(names, inputs, strict=True))

    def finished(job: Job, outcome: Outcome) -> None:
        rec = _record(job.name, by_name[job.name], outcome, opts)
        with atomic_path(out / job.name / STATUS) as tmp:
            tmp.write_text(json.dumps(rec, indent=2) + "\n")
        rows[job.name] = rec
        _write_tables(out, [rows[n] for n in names if n in rows])

    run_jobs(jobs, where or Where(), out, finished, skipped=len(inputs) - len(jobs), desc="capture",
             progress=opts.progress)  # fmt: skip
    ordered = [rows[n] for n in names]
    return BatchResult(ordered, len(jobs), _write_tables(out, ordered))
