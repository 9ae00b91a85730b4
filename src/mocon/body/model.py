"""The interface every body model implements (FreeBody, SMPLBody).

A body model maps per-frame pose (24 axis-angles), root translation and one shape vector to the 24
joints and the COCO-17 keypoints, differentiably in torch, and describes its rest skeleton and link
sizes so the physical character can be built for that shape.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import torch

from mocon.body.skeleton import NUM_JOINTS


@dataclass
class BodyOutput:
    joints: torch.Tensor  # (T, 24, 3) world positions
    keypoints: torch.Tensor  # (T, 17, 3) COCO-17 world positions
    rotations: torch.Tensor  # (T, 24, 3, 3) world orientation of each joint


@dataclass
class LinkBoxes:
    """Extent of the flesh around each joint's segment, in the canonical rest pose.

    For joint ``j``, the segment is the part of the body that moves with ``j`` (the vertices skinned
    mostly to ``j``). ``center[j]`` is the centre of that segment's bounding box relative to the joint
    position and ``half_extents[j]`` its half sizes along the canonical X, Y, Z axes (metres).
    """

    center: torch.Tensor  # (24, 3)
    half_extents: torch.Tensor  # (24, 3)


class BodyModel(ABC):
    """A differentiable body model on the SMPL 24-joint tree."""

    model_id: str
    num_betas: int

    @abstractmethod
    def rest_joints(self, shape: torch.Tensor) -> torch.Tensor:
        """(24, 3) joint positions of the rest (T-) pose for ``shape`` (num_betas,), canonical frame."""

    @abstractmethod
    def forward(self, poses: torch.Tensor, trans: torch.Tensor, shape: torch.Tensor) -> BodyOutput:
        """poses (T, 24, 3) axis-angle, trans (T, 3), shape (num_betas,) -> joints and keypoints."""

    @abstractmethod
    def link_boxes(self, shape: torch.Tensor) -> LinkBoxes:
        """Per-joint segment extents for building the physical character."""

    @staticmethod
    def check_pose_args(poses: torch.Tensor, trans: torch.Tensor) -> None:
        """Raise ValueError unless ``poses`` is (T, 24, 3) and ``trans`` (T, 3)."""
        if poses.dim() != 3 or poses.shape[1:] != (NUM_JOINTS, 3):
            raise ValueError(f"poses must be (T, {NUM_JOINTS}, 3), got {tuple(poses.shape)}")
        if trans.shape != (poses.shape[0], 3):
            raise ValueError(f"trans must be ({poses.shape[0]}, 3), got {tuple(trans.shape)}")

    def zero_shape(self) -> torch.Tensor:
        return torch.zeros(self.num_betas, dtype=torch.float64)

    def __call__(self, poses: torch.Tensor, trans: torch.Tensor, shape: torch.Tensor) -> BodyOutput:
        return self.forward(poses, trans, shape)
