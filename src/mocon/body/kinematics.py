"""Forward kinematics of the 24-joint tree, differentiable in torch.

For joint ``j`` with parent ``p(j)``, local rotation ``R_j`` (from the axis-angle ``theta_j``, Rodrigues)
and rest position ``J_j``:

    G_0 = R_0,                      x_0 = J_0 + t
    G_j = G_{p(j)} R_j,             x_j = x_{p(j)} + G_{p(j)} (J_j - J_{p(j)})

so the root's axis-angle rotates the whole body about the root joint and ``t`` translates it.
"""

from __future__ import annotations

import roma
import torch

from mocon.body.skeleton import NUM_JOINTS, PARENTS


def axis_angle_to_matrix(poses: torch.Tensor) -> torch.Tensor:
    """(..., 3) axis-angle -> (..., 3, 3) rotation matrices."""
    return roma.rotvec_to_rotmat(poses)


def forward_kinematics(
    poses: torch.Tensor, trans: torch.Tensor, rest_joints: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Pose the rest skeleton.

    Args:
        poses: (T, 24, 3) axis-angle per joint (joint 0 is the global orientation).
        trans: (T, 3) root translation.
        rest_joints: (24, 3) or (T, 24, 3) rest joint positions in the canonical frame.
    Returns:
        joints (T, 24, 3) world positions and rotations (T, 24, 3, 3) world orientations.
    """
    if poses.shape[-2:] != (NUM_JOINTS, 3):
        raise ValueError(f"poses must be (T, {NUM_JOINTS}, 3), got {tuple(poses.shape)}")
    local = axis_angle_to_matrix(poses)
    rest = rest_joints.expand(poses.shape[0], NUM_JOINTS, 3)
    rots: list[torch.Tensor] = [local[:, 0]]
    pos: list[torch.Tensor] = [rest[:, 0] + trans]
    for j in range(1, NUM_JOINTS):
        p = PARENTS[j]
        bone = (rest[:, j] - rest[:, p]).unsqueeze(-1)
        pos.append(pos[p] + (rots[p] @ bone).squeeze(-1))
        rots.append(rots[p] @ local[:, j])
    return torch.stack(pos, dim=1), torch.stack(rots, dim=1)
