"""BVH written by mocon.formats.bvh, read back by a third-party parser (the ``bvh`` package, not bvhio,
which the writer itself uses), so the file is checked against an independent reading of the format."""

import numpy as np
import pytest
from bvh import Bvh

from mocon.body.skeleton import JOINT_NAMES, NUM_JOINTS, PARENTS
from mocon.formats import bvh as mbvh
from mocon.formats import deepmimic
from mocon.motion import Motion


def _motion(t: int = 12) -> Motion:
    rng = np.random.default_rng(7)
    poses = rng.normal(scale=0.3, size=(t, NUM_JOINTS, 3))
    poses[:, 0] = [np.pi / 2, 0, 0]
    trans = np.cumsum(rng.normal(scale=0.02, size=(t, 3)), axis=0) + [0, 0, 0.05]
    return Motion(poses=poses, trans=trans, shape=np.zeros(10), fps=30.0)


@pytest.mark.parametrize("order", ["ZXY", "XYZ"])
def test_third_party_reader_sees_24_joints_and_all_frames(tmp_path, order):
    m, rest = _motion(), deepmimic.rest_joints()
    path = tmp_path / "m.bvh"
    mbvh.write_bvh(path, m, rest, order=order, up="z")
    mocap = Bvh(path.read_text())

    names = mocap.get_joints_names()
    assert len(names) == 24 and names[0] == "pelvis"
    assert sorted(names) == sorted(JOINT_NAMES)  # the file lists them depth first
    assert mocap.nframes == m.num_frames
    assert mocap.frame_time == pytest.approx(1.0 / m.fps, rel=1e-6)
    for name in names:
        j = JOINT_NAMES.index(name)
        rot = [f"{a}rotation" for a in order]
        want = ["Xposition", "Yposition", "Zposition", *rot] if j == 0 else rot
        assert mocap.joint_channels(name) == want
        if j:
            assert mocap.joint_parent(name).name == JOINT_NAMES[PARENTS[j]]
            np.testing.assert_allclose(mocap.joint_offset(name), rest[j] - rest[PARENTS[j]], atol=1e-5)
    # Z-up file: the root's position channels are the pelvis position, rest[0] + trans, every frame.
    xyz = ["Xposition", "Yposition", "Zposition"]
    pos = np.array(mocap.frames_joint_channels("pelvis", xyz), dtype=float)
    np.testing.assert_allclose(pos, rest[0] + m.trans, atol=1e-5)
    # The rotation channels hold finite angles in degrees.
    angles = np.array(mocap.frames_joint_channels("left_knee", [f"{a}rotation" for a in order]), dtype=float)
    assert angles.shape == (m.num_frames, 3) and np.isfinite(angles).all() and np.abs(angles).max() <= 360
