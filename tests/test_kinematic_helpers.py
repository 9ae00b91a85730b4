"""Shared helpers of the kinematic tests: the body model, a short clip, a stand-in body model.

The stand-in (used only when FreeBody is unavailable) is the DeepMimic rest skeleton scaled by the
first shape coefficient, with COCO-17 face keypoints offset from the head and the others on their
parent joints; it implements the BodyModel interface but has no link boxes.
"""

from __future__ import annotations

import numpy as np
import torch

from mocon.body.kinematics import forward_kinematics
from mocon.body.model import BodyModel, BodyOutput, LinkBoxes
from mocon.body.skeleton import COCO17_PARENT, NUM_KEYPOINTS

_FACE = {
    0: (0.0, 0.05, 0.1),
    1: (0.03, 0.08, 0.08),
    2: (-0.03, 0.08, 0.08),
    3: (0.07, 0.06, 0.0),
    4: (-0.07, 0.06, 0.0),
}


class StandInBody(BodyModel):
    model_id = "standin"
    num_betas = 10

    def __init__(self) -> None:
        from mocon.formats.deepmimic import rest_joints

        self._rest = torch.as_tensor(rest_joints(), dtype=torch.float64)
        off = torch.zeros(NUM_KEYPOINTS, 3, dtype=torch.float64)
        for k, v in _FACE.items():
            off[k] = torch.tensor(v, dtype=torch.float64)
        self._off = off

    def rest_joints(self, shape: torch.Tensor) -> torch.Tensor:
        return self._rest.to(shape.dtype) * (1.0 + 0.05 * shape[0])

    def link_boxes(self, shape: torch.Tensor) -> LinkBoxes:
        raise NotImplementedError

    def forward(self, poses: torch.Tensor, trans: torch.Tensor, shape: torch.Tensor) -> BodyOutput:
        shape = torch.as_tensor(shape).to(poses.dtype)
        joints, rots = forward_kinematics(poses, trans, self.rest_joints(shape))
        p = list(COCO17_PARENT)
        off = self._off.to(poses.dtype).expand(poses.shape[0], NUM_KEYPOINTS, 3)
        kp = joints[:, p] + (rots[:, p] @ off.unsqueeze(-1)).squeeze(-1)
        return BodyOutput(joints=joints, keypoints=kp, rotations=rots)


def body_model() -> BodyModel:
    """FreeBody when it loads, else the stand-in."""
    try:
        from mocon.body import load_body_model  # type: ignore[attr-defined]

        return load_body_model("free")
    except Exception:  # noqa: BLE001 - no loader (yet): try FreeBody itself, then the stand-in
        try:
            from mocon.body.free import FreeBody

            return FreeBody()
        except Exception:  # noqa: BLE001
            return StandInBody()


def clip(name: str = "walk", frames: int = 30, fps: float = 30.0):
    from mocon.formats.deepmimic import load_deepmimic

    return load_deepmimic(name, fps=fps).slice(0, frames)


def root_relative(j: np.ndarray) -> np.ndarray:
    return j - j[:, :1]
