"""A resumable tracking run: several trials of the beam tracker with checkpoints in a folder.

Layout of ``directory``: ``meta.json`` (the run's settings; a rerun with other settings is refused),
``trial_<i>.npz`` for each finished trial and ``current.npz`` for the beam of the running one, saved
atomically every ``checkpoint_every`` frames (``config/control.yaml``). A rerun loads the finished
trials and continues the running one where its last checkpoint left it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from mocon import config
from mocon.control.tracker import Keypoints2D, Tracker, TrackResult, TrialResult, TrialState
from mocon.errors import MoconError
from mocon.fileio import atomic_path
from mocon.motion import Motion


def save_trial(result: TrialResult, path: Path) -> None:
    arrays = {f"diag_{k}": v for k, v in result.diagnostics.items()}
    arrays.update(
        states=result.states,
        success=np.array(result.success),
        frames_done=np.array(result.frames_done),
        restarts=np.array(result.restarts),
        seed=np.array(result.seed),
        passes=np.array(result.passes),
    )
    if result.corrections is not None:
        arrays["corrections"] = result.corrections
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)


def load_trial(path: Path) -> TrialResult:
    with np.load(path, allow_pickle=False) as z:
        d = {k: z[k] for k in z.files}
    diag = {k.removeprefix("diag_"): v for k, v in d.items() if k.startswith("diag_")}
    return TrialResult(
        bool(d["success"]), int(d["frames_done"]), int(d["restarts"]), d["states"], diag, int(d["seed"]),
        d.get("corrections"), int(d["passes"]) if "passes" in d else 1,
    )


def claim_directory(directory: Path, meta: dict[str, Any]) -> None:
    """Write ``meta.json`` or check that the folder's checkpoint belongs to a run with these settings."""
    meta_path = directory / "meta.json"
    if meta_path.is_file():
        old = json.loads(meta_path.read_text())
        if old != meta:
            raise MoconError(
                f"{directory}: holds a checkpoint of another run ({old}); use another output folder "
                f"or delete {directory}"
            )
        return
    with atomic_path(meta_path) as tmp:
        tmp.write_text(json.dumps(meta, indent=2))


def run_tracking(
    tracker: Tracker,
    motion: Motion,
    keypoints: Keypoints2D | None,
    directory: Path,
    meta: dict[str, Any],
    trials: int = 1,
    seed: int = 0,
    progress: bool = True,
) -> TrackResult:
    """Track ``motion`` in ``trials`` trials (seeds ``seed + i``), resumable through ``directory``."""
    if trials < 1:
        raise MoconError(f"trials must be >= 1, got {trials}")
    claim_directory(directory, meta)
    every = max(1, int(config.load("control")["checkpoint_every"]))
    tracker.setup(motion, keypoints)
    total = tracker.num_frames
    results = []
    for i in range(trials):
        done_path = directory / f"trial_{i}.npz"
        if done_path.is_file():
            results.append(load_trial(done_path))
            continue
        state_path = directory / "current.npz"
        resume = TrialState.load(state_path) if state_path.is_file() else None
        if resume is not None and resume.seed != seed + i:
            resume = None
        desc = f"track {meta.get('sampler', '')} trial {i + 1}/{trials}"
        with tqdm(total=total, desc=desc, unit="frame", disable=not progress) as bar:
            bar.update(len(resume.beams) if resume else 1)

            def show(t: int, _total: int, bar: tqdm = bar, desc: str = desc) -> None:
                bar.set_description(f"{desc}, refine {tracker.refining}" if tracker.refining else desc, False)
                bar.n = t
                bar.refresh()

            def checkpoint(st: TrialState, path: Path = state_path) -> None:
                if len(st.beams) % every == 0:
                    st.save(path)

            res = tracker.run_trial(seed + i, progress=show, checkpoint=checkpoint, resume=resume)
        save_trial(res, done_path)
        state_path.unlink(missing_ok=True)
        results.append(res)
    return tracker.finish(results)
