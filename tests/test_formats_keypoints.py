import json

import numpy as np
import pytest

from mocon.body.skeleton import COCO17_NAMES
from mocon.errors import MoconError
from mocon.formats import keypoints as kp


def _coco17(rng, t):
    a = np.zeros((t, 17, 3))
    a[..., 0] = rng.uniform(0, 640, (t, 17))
    a[..., 1] = rng.uniform(0, 480, (t, 17))
    a[..., 2] = rng.uniform(0.1, 1.0, (t, 17))
    return np.round(a, 3)


def test_kp_json_round_trip_and_atomic(tmp_path):
    rng = np.random.default_rng(0)
    track = kp.KeypointTrack(_coco17(rng, 5), fps=25.0, width=640, height=480, source="clip.mp4")
    path = tmp_path / "kp.json"
    kp.write_kp_json(path, track)
    raw = json.loads(path.read_text())
    assert raw["format"] == "mocon-keypoints" and raw["frames"] == 5 and raw["width"] == 640
    back = kp.read_keypoints(path)
    np.testing.assert_allclose(back.keypoints, track.keypoints, atol=1e-4)
    assert (back.fps, back.width, back.height) == (25.0, 640, 480)
    assert [p.name for p in tmp_path.iterdir()] == ["kp.json"]  # no temporary left behind
    before = path.read_text()
    unserialisable = kp.KeypointTrack(track.keypoints, fps=25.0, source={"not", "json"})  # fails mid-write
    with pytest.raises(TypeError):
        kp.write_kp_json(path, unserialisable)
    assert path.read_text() == before and [p.name for p in tmp_path.iterdir()] == ["kp.json"]


def test_kp_json_errors_name_file_frame_field(tmp_path):
    rng = np.random.default_rng(1)
    doc = {
        "format": "mocon-keypoints",
        "fps": 30,
        "width": None,
        "height": None,
        "frames": 3,
        "keypoints": _coco17(rng, 2).tolist(),
    }
    (tmp_path / "short.json").write_text(json.dumps(doc))
    with pytest.raises(
        MoconError, match=r"short.json: field 'frames' claims 3 frames, field 'keypoints' has 2"
    ):
        kp.read_keypoints(tmp_path / "short.json")
    doc["frames"] = 2
    doc["keypoints"][1] = doc["keypoints"][1][:16]
    (tmp_path / "count.json").write_text(json.dumps(doc))
    with pytest.raises(
        MoconError, match=r"count.json: frame 1: field 'keypoints' must have 17 keypoints, got 16"
    ):
        kp.read_keypoints(tmp_path / "count.json")


def test_alphapose_picks_main_person_and_orders_frames(tmp_path):
    rng = np.random.default_rng(2)
    a = _coco17(rng, 3)
    other = _coco17(rng, 3)
    dets = []
    for f in (2, 0, 1):  # out of order on purpose; frame 3 has no detection
        dets.append(
            {
                "image_id": f"{f}.jpg",
                "category_id": 1,
                "keypoints": a[f].ravel().tolist(),
                "score": 2.5,
                "idx": 1,
            }
        )
        if f != 1:
            dets.append(
                {
                    "image_id": f"{f}.jpg",
                    "category_id": 1,
                    "keypoints": other[f].ravel().tolist(),
                    "score": 3.0,
                    "idx": 7,
                }
            )
    dets.append({"image_id": "4.jpg", "keypoints": a[0].ravel().tolist(), "score": 1.0, "idx": 1})
    (tmp_path / "alphapose-results.json").write_text(json.dumps(dets))
    track = kp.read_keypoints(tmp_path / "alphapose-results.json", fps=24)
    assert track.num_frames == 5 and track.fps == 24.0
    np.testing.assert_allclose(track.keypoints[:3], a)  # person idx 1 (seen in most images), not idx 7
    assert (track.keypoints[3] == 0).all()  # image 3 had no detection
    bad = dets[:1] + [{"image_id": "1.jpg", "keypoints": [0.0] * 50, "score": 1, "idx": 1}]
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    with pytest.raises(
        MoconError,
        match=r"bad.json: frame 0 \(image '1.jpg'\): field 'keypoints' must have 51 numbers, got 50",
    ):
        kp.read_keypoints(tmp_path / "bad.json")


def test_openpose_folder_maps_body25_to_coco17(tmp_path):
    body25 = [
        "Nose",
        "Neck",
        "RShoulder",
        "RElbow",
        "RWrist",
        "LShoulder",
        "LElbow",
        "LWrist",
        "MidHip",
        "RHip",
        "RKnee",
        "RAnkle",
        "LHip",
        "LKnee",
        "LAnkle",
        "REye",
        "LEye",
        "REar",
        "LEar",
        "LBigToe",
        "LSmallToe",
        "LHeel",
        "RBigToe",
        "RSmallToe",
        "RHeel",
    ]
    for f in (10, 2):  # names sort by number, not text
        pts = np.zeros((25, 3))
        pts[:, 0] = np.arange(25) + 100 * f  # x encodes the BODY_25 index
        pts[:, 2] = 0.9
        weak = pts.copy()
        weak[:, 2] = 0.1
        people = [{"pose_keypoints_2d": weak.ravel().tolist()}, {"pose_keypoints_2d": pts.ravel().tolist()}]
        (tmp_path / f"vid_{f:012d}_keypoints.json").write_text(json.dumps({"version": 1.3, "people": people}))
    (tmp_path / "vid_000000000005_keypoints.json").write_text(json.dumps({"people": []}))
    track = kp.read_keypoints(tmp_path)
    assert track.num_frames == 3
    names = [body25[int(x) % 100] for x in track.keypoints[0, :, 0]]
    expect = [n.replace("left_", "L").replace("right_", "R") for n in COCO17_NAMES]
    assert [n.lower() for n in names] == [e.replace("_", "").lower() for e in expect]
    assert track.keypoints[0, 0, 0] == 200 and track.keypoints[2, 0, 0] == 1000  # frame 2, then 10
    assert (track.keypoints[1] == 0).all() and (track.keypoints[[0, 2], :, 2] == 0.9).all()
    (tmp_path / "vid_000000000011_keypoints.json").write_text(
        json.dumps({"people": [{"pose_keypoints_2d": [1.0] * 74}]})
    )
    with pytest.raises(
        MoconError, match=r"vid_000000000011_keypoints.json: frame 3: field 'pose_keypoints_2d'"
    ):
        kp.read_keypoints(tmp_path)


def test_coco_annotations_follow_images(tmp_path):
    rng = np.random.default_rng(3)
    a = _coco17(rng, 2)
    flags = np.where(rng.random((2, 17)) > 0.3, 2, 0)
    raw = a.copy()
    raw[..., 2] = flags
    raw[flags == 0] = 0
    doc = {
        "images": [
            {"id": 9, "file_name": "f_0002.jpg", "width": 640, "height": 480},
            {"id": 4, "file_name": "f_0001.jpg", "width": 640, "height": 480},
        ],
        "annotations": [
            {"image_id": 9, "keypoints": raw[1].ravel().tolist(), "num_keypoints": 17},
            {"image_id": 4, "keypoints": raw[0].ravel().tolist(), "num_keypoints": 17},
        ],
        "categories": [{"id": 1, "name": "person", "keypoints": list(COCO17_NAMES)}],
    }
    (tmp_path / "person_keypoints.json").write_text(json.dumps(doc))
    track = kp.read_keypoints(tmp_path / "person_keypoints.json")
    assert (track.width, track.height, track.num_frames) == (640, 480, 2)
    np.testing.assert_allclose(track.keypoints[..., :2], raw[..., :2])
    np.testing.assert_array_equal(track.keypoints[..., 2], (flags > 0).astype(float))
    doc["annotations"][0]["image_id"] = 77
    (tmp_path / "orphan.json").write_text(json.dumps(doc))
    with pytest.raises(
        MoconError, match=r"orphan.json: annotation 0: field 'image_id' 77 is not in 'images'"
    ):
        kp.read_keypoints(tmp_path / "orphan.json")


def test_unknown_format(tmp_path):
    (tmp_path / "x.json").write_text('{"hello": 1}')
    with pytest.raises(MoconError, match="x.json: not a known keypoint format"):
        kp.read_keypoints(tmp_path / "x.json")


def test_keypoint_arrays_npz_and_npy(tmp_path):
    from mocon.formats.keypoints import read_keypoints

    rng = np.random.default_rng(3)
    xy, conf = rng.uniform(0, 500, size=(6, 17, 2)), rng.uniform(0, 1, size=(6, 17))
    np.savez(tmp_path / "kp.npz", keypoints=xy, confidence=conf, fps=np.array(25.0), width=640, height=480)
    track = read_keypoints(tmp_path / "kp.npz")
    np.testing.assert_allclose(track.keypoints[..., :2], xy)
    np.testing.assert_allclose(track.keypoints[..., 2], conf)
    assert (track.fps, track.width, track.height) == (25.0, 640, 480)
    np.save(tmp_path / "kp.npy", track.keypoints)
    assert read_keypoints(tmp_path / "kp.npy", fps=10.0).fps == 10.0
    np.savez(tmp_path / "bad.npz", keypoints=xy)
    with pytest.raises(MoconError, match=r"bad.npz: .*needs a field 'confidence'"):
        read_keypoints(tmp_path / "bad.npz")


def test_seen_span_is_the_longest_stretch_with_the_person_across_short_gaps():
    rng = np.random.default_rng(3)
    a = _coco17(rng, 40)
    a[:3, :, 2] = 0.0  # not yet in view
    a[10:13, :, 2] = 0.0  # hidden 0.3 s: bridged
    a[20:30, :, 2] = 0.0  # hidden 1 s: a new stretch
    a[5, 4:, 2] = 0.01  # 4 confident keypoints: unseen
    track = kp.KeypointTrack(a, fps=10.0)
    assert track.seen_span(max_gap=0.5, min_keypoints=6, min_confidence=0.05) == (3, 20)
    assert track.seen_span(max_gap=2.0, min_keypoints=6, min_confidence=0.05) == (3, 40)
    assert track.seen_span(max_gap=0.05, min_keypoints=6, min_confidence=0.05) == (30, 40)
    assert track.seen_span(max_gap=0.5, min_keypoints=18, min_confidence=0.05) == (0, 0)
    part = track.slice(3, 20)
    assert part.num_frames == 17 and part.fps == 10.0
    np.testing.assert_array_equal(part.keypoints, a[3:20])
