import re

import numpy as np
import pytest
import torch

from mocon.body.kinematics import forward_kinematics
from mocon.body.skeleton import JOINT_INDEX, JOINT_NAMES
from mocon.errors import MoconError
from mocon.formats import bvh, deepmimic
from mocon.formats.retarget import Y_UP_TO_Z_UP
from mocon.motion import Motion


def _fk(m: Motion, rest: np.ndarray) -> np.ndarray:
    j, _ = forward_kinematics(torch.tensor(m.poses), torch.tensor(m.trans), torch.tensor(rest))
    return j.numpy()


def _motion(t: int = 8) -> Motion:
    rng = np.random.default_rng(3)
    poses = rng.normal(scale=0.4, size=(t, 24, 3))
    poses[:, 0] = [np.pi / 2, 0, 0]  # upright in the Z-up world
    return Motion(
        poses=poses, trans=rng.normal(scale=0.2, size=(t, 3)) + [0, 0, 0.9], shape=np.zeros(10), fps=25.0
    )


def _bvhio_positions(path, names):
    """World positions of named joints, frame by frame, by bvhio's own hierarchy evaluation."""
    from bvhio import readAsHierarchy  # after mocon.formats.bvh, which silences PyGLM's import warning

    root = readAsHierarchy(str(path))
    joints = {j.Name: j for j, _, _ in root.layout()}
    frames = root.getKeyframeRange()[1] + 1
    out = np.zeros((frames, len(names), 3))
    for f in range(frames):
        root.loadPose(f)
        out[f] = [list(joints[n].PositionWorld) for n in names]
    return out


@pytest.mark.parametrize(("order", "up"), [("ZXY", "y"), ("XYZ", "y"), ("XYZ", "z")])
def test_round_trip_joint_positions(tmp_path, order, up):
    m, rest = _motion(), deepmimic.rest_joints()
    path = tmp_path / "m.bvh"
    bvh.write_bvh(path, m, rest, order=order, up=up)
    text = path.read_text()
    assert "ROOT pelvis" in text and "JOINT right_hand" in text and "Frame Time: 0.04" in text
    assert f"CHANNELS 6 Xposition Yposition Zposition {' '.join(a + 'rotation' for a in order)}" in text
    back, rest_back = bvh.read_bvh(path, up=up)
    assert back.num_frames == m.num_frames and back.fps == pytest.approx(25.0)
    np.testing.assert_allclose(_fk(back, rest_back), _fk(m, rest), atol=2e-5)
    # and the file, evaluated by bvhio itself, puts every joint where our FK does (Y-up file)
    world = _bvhio_positions(path, JOINT_NAMES)
    if up == "y":
        world = world @ Y_UP_TO_Z_UP.T
    np.testing.assert_allclose(world, _fk(m, rest), atol=2e-5)
    names, positions, fps = bvh.bvh_joint_positions(path, up=up)  # the file's joints, not retargeted
    assert sorted(names) == sorted(JOINT_NAMES) and fps == pytest.approx(25.0)
    in_smpl_order = positions[:, [names.index(n) for n in JOINT_NAMES]]
    np.testing.assert_allclose(in_smpl_order, _fk(m, rest), atol=2e-5)


def test_y_up_file_stands_upright(tmp_path):
    m, rest = _motion(2), deepmimic.rest_joints()
    m.poses[:] = 0
    m.poses[:, 0] = [np.pi / 2, 0, 0]
    bvh.write_bvh(tmp_path / "s.bvh", m, rest)
    head, foot = _bvhio_positions(tmp_path / "s.bvh", ["head", "left_foot"])[0]
    assert head[1] - foot[1] > 1.0  # +Y up in the file


_MIXAMO = {"pelvis": "mixamorig:Hips", "spine1": "mixamorig:Spine", "spine2": "mixamorig:Spine1",
           "spine3": "mixamorig:Spine2", "neck": "mixamorig:Neck", "head": "mixamorig:Head",
           "left_hip": "mixamorig:LeftUpLeg", "left_knee": "mixamorig:LeftLeg",
           "left_ankle": "mixamorig:LeftFoot", "left_foot": "mixamorig:LeftToeBase",
           "right_hip": "mixamorig:RightUpLeg",
           "right_knee": "mixamorig:RightLeg", "right_ankle": "mixamorig:RightFoot",
           "right_foot": "mixamorig:RightToeBase", "left_collar": "mixamorig:LeftShoulder",
           "left_shoulder": "mixamorig:LeftArm", "left_elbow": "mixamorig:LeftForeArm",
           "left_wrist": "mixamorig:LeftHand", "left_hand": "mixamorig:LeftHandIndex1",
           "right_collar": "mixamorig:RightShoulder", "right_shoulder": "mixamorig:RightArm",
           "right_elbow": "mixamorig:RightForeArm", "right_wrist": "mixamorig:RightHand",
           "right_hand": "mixamorig:RightHandIndex1"}  # fmt: skip


def test_mocap_names_map_onto_smpl(tmp_path):
    m, rest = _motion(), deepmimic.rest_joints()
    path = tmp_path / "mixamo.bvh"
    m_cm = Motion(poses=m.poses, trans=m.trans * 100, shape=m.shape, fps=m.fps)
    bvh.write_bvh(path, m_cm, rest * 100)  # centimetres
    text = path.read_text()
    for smpl, mixamo in sorted(_MIXAMO.items(), key=lambda kv: -len(kv[0])):
        text = re.sub(rf"\b(ROOT|JOINT) {smpl}\n", rf"\1 {mixamo}\n", text)
    path.write_text(text)
    back, rest_back = bvh.read_bvh(path, scale=0.01)
    mapped = [j for j in range(24) if JOINT_NAMES[j] not in ("left_hand", "right_hand")]
    np.testing.assert_allclose(_fk(back, rest_back)[:, mapped], _fk(m, rest)[:, mapped], atol=1e-5)
    # the hand tips (LeftHandIndex1) have no SMPL name: those joints sit on the wrists
    np.testing.assert_allclose(rest_back[JOINT_INDEX["left_hand"]], rest_back[JOINT_INDEX["left_wrist"]])


def test_collar_and_shoulder_names_of_either_convention():
    cmu = ["Hips", "LeftShoulder", "LeftArm", "LeftForeArm", "Root"]  # Mixamo / CMU: Shoulder = clavicle
    assert bvh.smpl_joint_names(cmu) == ["pelvis", "left_collar", "left_shoulder", "left_elbow", None]
    biovision = ["Hips", "LeftCollar", "LeftShoulder", "LeftElbow", "LeftWrist"]  # Shoulder = upper arm
    assert bvh.smpl_joint_names(biovision) == ["pelvis", "left_collar", "left_shoulder", "left_elbow",
                                               "left_wrist"]  # fmt: skip


def test_biovision_upper_arm_is_driven(tmp_path):
    m, rest = _motion(), deepmimic.rest_joints()
    path = tmp_path / "biovision.bvh"
    bvh.write_bvh(path, m, rest)
    text = path.read_text()
    for smpl, name in (("left_collar", "LeftCollar"), ("left_shoulder", "LeftShoulder")):
        text = re.sub(rf"\bJOINT {smpl}\n", f"JOINT {name}\n", text)
    path.write_text(text)
    back, rest_back = bvh.read_bvh(path)
    elbow = JOINT_INDEX["left_elbow"]  # placed by the upper arm's rotation (left as the collar's before)
    np.testing.assert_allclose(_fk(back, rest_back)[:, elbow], _fk(m, rest)[:, elbow], atol=1e-5)


def test_rest_facing_other_way_is_turned_to_smpl_frame(tmp_path):
    """A file whose rest skeleton faces -Z (left hip at -X) imports with SMPL's canonical rest."""
    m, rest = _motion(3), deepmimic.rest_joints()
    turned = rest * [-1, 1, -1]  # 180 deg about Y
    m.poses[:, 1:] = 0
    bvh.write_bvh(tmp_path / "t.bvh", m, turned)
    back, rest_back = bvh.read_bvh(tmp_path / "t.bvh")
    np.testing.assert_allclose(rest_back, rest - rest[0], atol=1e-6)
    np.testing.assert_allclose(_fk(back, rest_back), _fk(m, turned), atol=2e-5)  # same world positions


def test_retarget_onto_another_rest_keeps_bone_directions(tmp_path):
    m, rest = _motion(), deepmimic.rest_joints()
    bvh.write_bvh(tmp_path / "m.bvh", m, rest)
    other = rest * 1.2  # a taller body
    back, used = bvh.read_bvh(tmp_path / "m.bvh", rest=other)
    assert used is not None and np.allclose(used, other)
    a, b = _fk(m, rest), _fk(back, other)
    for j in (JOINT_INDEX["left_knee"], JOINT_INDEX["right_elbow"], JOINT_INDEX["head"]):
        p = [JOINT_INDEX["left_hip"], JOINT_INDEX["right_shoulder"], JOINT_INDEX["neck"]][
            (JOINT_INDEX["left_knee"], JOINT_INDEX["right_elbow"], JOINT_INDEX["head"]).index(j)
        ]
        np.testing.assert_allclose(b[:, j] - b[:, p], 1.2 * (a[:, j] - a[:, p]), atol=1e-5)


def test_bad_files_name_file_and_field(tmp_path):
    m, rest = _motion(4), deepmimic.rest_joints()
    good = tmp_path / "g.bvh"
    bvh.write_bvh(good, m, rest)
    lines = good.read_text().splitlines()
    short = tmp_path / "short.bvh"
    short.write_text("\n".join(lines[:-2]) + "\n")  # claims 4 frames, has 2
    with pytest.raises(MoconError, match=r"short.bvh: field 'Frames' claims 4 frames, the file has 2"):
        bvh.read_bvh(short)
    row = tmp_path / "row.bvh"
    row.write_text("\n".join([*lines[:-1], " ".join(lines[-1].split()[:-1])]) + "\n")
    with pytest.raises(MoconError, match=r"row.bvh: frame 3 has 74 values, the hierarchy has 75 channels"):
        bvh.read_bvh(row)
    nan = tmp_path / "nan.bvh"
    nan.write_text("\n".join([*lines[:-1], "nan " + " ".join(lines[-1].split()[1:])]) + "\n")
    with pytest.raises(MoconError, match=r"nan.bvh: field 'trans' is not finite at frame 3"):
        bvh.read_bvh(nan)
    with pytest.raises(MoconError, match="order"):
        bvh.write_bvh(tmp_path / "x.bvh", m, rest, order="YYY")
    assert not (tmp_path / "x.bvh").exists()
