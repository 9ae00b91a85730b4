"""AMASS (Mahmood et al., ICCV 2019): SMPL-H motions, the prior's training data.

Layout read: the release's per-subset archives unpacked under ROOT, one npz per clip::

    ROOT/<subset>/<subject>/<clip>_poses.npz   poses (T, 156) axis-angles (SMPL-H: 52 joints),
                                               trans (T, 3) metres, betas (16,), mocap_framerate,
                                               gender, dmpls (T, 8)

AMASS's world is Z-up, in metres, like ours. The body joints are read by :meth:`Motion.load` (the
first 22 SMPL-H joints are SMPL's; SMPL's hand joints are set to the identity). The 3D ground-truth
joints come from a body model's forward pass (``body``: SMPL(-H) via ``smplx`` for the real betas);
files holding a ``joints`` (T, 24, 3) array (our own exports) need no body model.

The paper has no AMASS test split: ``sequences=None`` loads every ``*.npz`` under ROOT (sorted);
otherwise each entry is a path relative to ROOT, with or without ``.npz``.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from collections.abc import Sequence as Seq
from pathlib import Path

import numpy as np
import torch

from mocon.body.model import BodyModel
from mocon.body.skeleton import JOINT_NAMES as SMPL_NAMES
from mocon.errors import MoconError
from mocon.eval.datasets.common import Sequence, as_path, require_dir, require_file
from mocon.motion import Motion

# The SMPL joints that sit where COCO-17 keypoints do (hips and shoulders only approximately).
_COCO_OF_SMPL = {1: 11, 2: 12, 4: 13, 5: 14, 7: 15, 8: 16, 16: 5, 17: 6, 18: 7, 19: 8, 20: 9, 21: 10}
TO_COCO = tuple(_COCO_OF_SMPL.get(j, -1) for j in range(24))


def smpl_sequence(
    name: str, motion: Motion, joints: np.ndarray, dataset: str, source: str, **extra: object
) -> Sequence:
    """A :class:`Sequence` whose ground truth is the 24 SMPL joints ``joints`` (T, 24, 3) of the
    body-model ``motion`` (AMASS, the embedded benchmark); ``extra`` (keypoints, camera, ...) as is."""
    return Sequence(
        name=name, fps=motion.fps, joints=joints, joint_names=SMPL_NAMES, to_smpl=tuple(range(24)),
        to_coco=TO_COCO, dataset=dataset, motion=motion, source=source, **extra,
    )  # fmt: skip


def load_amass(
    root: str | os.PathLike[str],
    sequences: Seq[str] | None = None,
    body: BodyModel | None = None,
    fps: float | None = None,
) -> Iterator[Sequence]:
    """Yield AMASS clips as sequences on the SMPL tree (resampled to ``fps`` when given)."""
    root = as_path(root)
    require_dir(root, "the AMASS folder (<subset>/<subject>/*_poses.npz)")
    if sequences is None:
        files = sorted(p for p in root.rglob("*.npz") if p.is_file())
        if not files:
            raise MoconError(f"{root}: no .npz files (expected AMASS <subset>/<subject>/*_poses.npz)")
    else:
        files = []
        for s in sequences:
            p = root / s
            if not p.is_file() and p.suffix != ".npz":
                p = p.with_name(p.name + ".npz")
            files.append(require_file(p, "an AMASS clip npz"))
    return _iter_amass(root, files, body, fps)


def _iter_amass(
    root: Path, files: list[Path], body: BodyModel | None, fps: float | None
) -> Iterator[Sequence]:
    for path in files:
        motion = Motion.load(path)
        with np.load(path, allow_pickle=False) as npz:
            stored = np.asarray(npz["joints"], dtype=np.float64) if "joints" in npz.files else None
        if stored is not None:
            if stored.shape != (motion.num_frames, 24, 3):
                raise MoconError(
                    f"{path}: field 'joints' must be ({motion.num_frames}, 24, 3), got {stored.shape}"
                )
            joints = stored
        elif body is not None:
            joints = _forward(body, motion)
        else:
            raise MoconError(
                f"{path}: AMASS ground-truth joints come from the body model; pass body= (SMPL-H via smplx)"
            )
        name = str(path.relative_to(root).with_suffix("")).replace(os.sep, "/")
        seq = smpl_sequence(name, motion, joints, "amass", str(path))
        yield seq.resample(fps) if fps else seq


def _forward(body: BodyModel, motion: Motion) -> np.ndarray:
    shape = torch.zeros(body.num_betas, dtype=torch.float64)
    n = min(body.num_betas, motion.shape.size)
    shape[:n] = torch.as_tensor(motion.shape[:n])
    with torch.no_grad():
        out = body(torch.as_tensor(motion.poses), torch.as_tensor(motion.trans), shape)
    return out.joints.detach().cpu().numpy().astype(np.float64)
