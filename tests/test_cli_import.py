import json

import numpy as np
import pytest

from mocon.cli import main
from mocon.formats import bvh, deepmimic
from mocon.motion import Motion


def _amass(path, poses, fps=120.0):
    np.savez(
        path,
        poses=poses,
        trans=np.zeros((poses.shape[0], 3)),
        betas=np.zeros(16),
        mocap_framerate=np.array(fps),
        gender=np.array("male"),
    )


def test_import_clip_writes_motion(tmp_path, capsys):
    out = tmp_path / "walk.npz"
    assert main(["import", "walk", "-o", str(out), "--fps", "15"]) == 0
    m = Motion.load(out)
    assert m.fps == 15.0 and m.num_frames == 20  # 38 rows of 1/30 s at 15 fps
    ref = deepmimic.load_deepmimic("humanoid3d_walk")
    np.testing.assert_allclose(m.poses[0], ref.poses[0], atol=1e-9)
    assert "frames=20" in capsys.readouterr().out


def test_import_amass_smplh_and_bvh(tmp_path):
    poses = np.random.default_rng(0).normal(scale=0.2, size=(6, 156))
    _amass(tmp_path / "a.npz", poses)
    assert main(["import", str(tmp_path / "a.npz"), "-o", str(tmp_path / "a_out.npz")]) == 0
    m = Motion.load(tmp_path / "a_out.npz")
    np.testing.assert_allclose(m.poses[:, :22].reshape(6, -1), poses[:, :66])
    assert m.gender == "male" and m.fps == 120.0

    clip = deepmimic.load_deepmimic("run")
    bvh.write_bvh(tmp_path / "run.bvh", clip, deepmimic.rest_joints(), scale=100.0)  # centimetres
    assert (
        main(["import", str(tmp_path / "run.bvh"), "-o", str(tmp_path / "run.npz"), "--bvh-scale", "0.01"])
        == 0
    )
    back = Motion.load(tmp_path / "run.npz")
    assert back.num_frames == clip.num_frames
    np.testing.assert_allclose(back.trans, clip.trans, atol=1e-5)  # rest pelvis at the origin in both


def _fails(args, capsys, *needles):
    code = main(args)
    err = capsys.readouterr().err.strip()
    assert code != 0, err
    assert err.startswith("mocon: error: ") and "\n" not in err
    for n in needles:
        assert n in err, err
    return err


def test_bad_inputs_one_line_nonzero_nothing_written(tmp_path, capsys):
    out = tmp_path / "out.npz"
    # truncated npz
    _amass(tmp_path / "full.npz", np.zeros((4, 72)))
    raw = (tmp_path / "full.npz").read_bytes()
    (tmp_path / "trunc.npz").write_bytes(raw[: len(raw) // 2])
    _fails(["import", str(tmp_path / "trunc.npz"), "-o", str(out)], capsys, "trunc.npz", "npz")
    # NaN poses
    poses = np.zeros((5, 72))
    poses[3, 7] = np.nan
    _amass(tmp_path / "nan.npz", poses)
    _fails(["import", str(tmp_path / "nan.npz"), "-o", str(out)], capsys, "nan.npz", "'poses'", "frame 3")
    # unknown clip
    _fails(["import", "moonwalk", "-o", str(out)], capsys, "moonwalk", "valid names", "backflip")
    # keypoint JSON with a wrong count
    bad_kp = [{"image_id": "0.jpg", "keypoints": [1.0] * 48, "score": 1.0, "idx": 0}]
    (tmp_path / "ap.json").write_text(json.dumps(bad_kp))
    _fails(
        ["import", str(tmp_path / "ap.json"), "-o", str(tmp_path / "kp.json")],
        capsys,
        "ap.json",
        "frame 0",
        "'keypoints'",
        "51",
    )
    # missing file, wrong output kind
    _fails(["import", str(tmp_path / "none.bvh"), "-o", str(out)], capsys, "none.bvh", "no such file")
    _fails(["import", "walk", "-o", str(tmp_path / "walk.bvh")], capsys, ".npz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ap.json", "full.npz", "nan.npz", "trunc.npz"]


def test_import_keypoints_to_kp_json(tmp_path):
    kps = np.random.default_rng(1).uniform(0.1, 1.0, size=(3, 17, 3))
    dets = [
        {"image_id": f"{i}.jpg", "keypoints": kps[i].ravel().tolist(), "score": 1.0, "idx": 0}
        for i in range(3)
    ]
    (tmp_path / "ap.json").write_text(json.dumps(dets))
    assert main(["import", str(tmp_path / "ap.json"), "-o", str(tmp_path / "kp.json"), "--fps", "25"]) == 0
    doc = json.loads((tmp_path / "kp.json").read_text())
    assert doc["format"] == "mocon-keypoints" and doc["fps"] == 25.0 and doc["frames"] == 3
    np.testing.assert_allclose(doc["keypoints"], kps, atol=1e-4)


@pytest.mark.parametrize("fps", ["0", "-5"])
def test_bad_fps(tmp_path, capsys, fps):
    _fails(["import", "walk", "-o", str(tmp_path / "w.npz"), "--fps", fps], capsys, "fps")
