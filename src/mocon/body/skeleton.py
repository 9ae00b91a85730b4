"""The SMPL 24-joint kinematic tree and the physical character's subset of it.

Every stage uses this one tree: body models output its 24 joints, motions store one axis-angle per
joint, and the physical character (supplement, Table "Control parameters") is built on it.

Canonical rest frame (SMPL's): +Y up, the body faces +Z, the person's left is +X. The world is Z-up
(gravity along -Z); the root orientation of a motion carries the canonical frame into the world.
"""

from __future__ import annotations

from dataclasses import dataclass

JOINT_NAMES: tuple[str, ...] = (
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
)
PARENTS: tuple[int, ...] = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21)
NUM_JOINTS = 24
JOINT_INDEX: dict[str, int] = {name: i for i, name in enumerate(JOINT_NAMES)}

COCO17_NAMES: tuple[str, ...] = (
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
)
NUM_KEYPOINTS = 17
# The SMPL joint each COCO-17 keypoint is rigidly attached to (FreeBody places keypoints this way).
COCO17_PARENT: tuple[int, ...] = (15, 15, 15, 15, 15, 16, 17, 18, 19, 20, 21, 1, 2, 4, 5, 7, 8)


@dataclass(frozen=True)
class PhysicalJoint:
    """One joint of the physical character: the paper's name and the SMPL joint it drives."""

    name: str  # the paper's joint name, the key into the character tables (config/character.yaml)
    smpl: int  # SMPL joint index whose rotation this joint carries
    movable: bool  # False: fixed (welded to its parent), no DOF


# The paper's physical subset (supplement, "Physical character creation" and Table "Control
# parameters"): 17 spherical movable joints (51 DOF) + 2 fixed wrists; with the 6-DOF free root, 57 DOF.
# Feet (10, 11) and hands (22, 23) are fixed and belong to the ankle and wrist links.
PHYSICAL_JOINTS: tuple[PhysicalJoint, ...] = (
    PhysicalJoint("left_hip", 1, True),
    PhysicalJoint("left_knee", 4, True),
    PhysicalJoint("left_ankle", 7, True),
    PhysicalJoint("right_hip", 2, True),
    PhysicalJoint("right_knee", 5, True),
    PhysicalJoint("right_ankle", 8, True),
    PhysicalJoint("lower_back", 3, True),
    PhysicalJoint("upper_back", 6, True),
    PhysicalJoint("chest", 9, True),
    PhysicalJoint("lower_neck", 12, True),
    PhysicalJoint("upper_neck", 15, True),
    PhysicalJoint("left_clavicle", 13, True),
    PhysicalJoint("left_shoulder", 16, True),
    PhysicalJoint("left_elbow", 18, True),
    PhysicalJoint("left_wrist", 20, False),
    PhysicalJoint("right_clavicle", 14, True),
    PhysicalJoint("right_shoulder", 17, True),
    PhysicalJoint("right_elbow", 19, True),
    PhysicalJoint("right_wrist", 21, False),
)
MOVABLE_JOINTS: tuple[PhysicalJoint, ...] = tuple(j for j in PHYSICAL_JOINTS if j.movable)
# SMPL indices of the 17 movable joints, in the order of the 51-D target pose / correction vector.
MOVABLE_SMPL: tuple[int, ...] = tuple(j.smpl for j in MOVABLE_JOINTS)
# SMPL joints merged into their parent link (no DOF in the character): feet and hands.
FIXED_SMPL: tuple[int, ...] = (10, 11, 20, 21, 22, 23)
END_EFFECTORS: tuple[int, ...] = (10, 11, 22, 23, 15)  # feet, hands, head (balance term L_ban)
FEET: tuple[int, ...] = (10, 11)
ANKLES: tuple[int, ...] = (7, 8)
NUM_ACTUATED_DOF = 3 * len(MOVABLE_JOINTS)  # 51

# Left/right pairs for mirroring (joint indices, keypoint indices).
JOINT_MIRROR: tuple[int, ...] = tuple(
    JOINT_INDEX[n.replace("left_", "R_").replace("right_", "left_").replace("R_", "right_")]
    for n in JOINT_NAMES
)
COCO17_MIRROR: tuple[int, ...] = tuple(
    COCO17_NAMES.index(n.replace("left_", "R_").replace("right_", "left_").replace("R_", "right_"))
    for n in COCO17_NAMES
)


def children(joint: int) -> tuple[int, ...]:
    """Indices of the joints whose parent is ``joint``."""
    return tuple(i for i, p in enumerate(PARENTS) if p == joint)
