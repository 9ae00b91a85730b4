"""2D keypoint files as one track of COCO-17 keypoints.

A :class:`KeypointTrack` is an array ``(T, 17, 3)``: pixel ``x`` (right), pixel ``y`` (down), confidence
in ``[0, 1]`` (0: not detected; its x, y are then 0), in the COCO-17 order of
:data:`mocon.body.skeleton.COCO17_NAMES`, plus the frame rate, the image size when known and the source.

Readers (:func:`read_keypoints` picks one from the file's content):

* **AlphaPose** result JSON: a list of ``{"image_id", "keypoints": [51 floats], "score", "idx"}``
  (several per image when several people are detected). The track is the person ``idx`` seen in most
  images (or ``person`` when given); without ``idx``, the highest ``score`` per image. Images are
  ordered by the number in their name; numbered images with no detection become frames of confidence 0.
* **OpenPose**: a folder of per-frame ``*_keypoints.json`` (or one such file), each with
  ``"people": [{"pose_keypoints_2d": [...]}]``; BODY_25 (75 numbers) or COCO-18 (54) mapped to COCO-17.
  Files are ordered by the number in their name; per frame the person with the highest summed
  confidence is taken; an empty ``people`` list is a frame of confidence 0.
* **COCO** keypoint JSON: ``{"images": [{"id", "file_name", "width", "height"}], "annotations":
  [{"image_id", "keypoints": [51 numbers], "score"?}]}``; frames follow the images sorted by file name;
  per image the annotation with the highest ``score`` (else most labelled keypoints). Visibility flags
  ``v`` (0, 1, 2) become confidence ``v > 0``.
* **mocon** ``kp.json`` (ours, :func:`write_kp_json`)::

      {"format": "mocon-keypoints", "version": 1, "layout": "coco17", "fps": 30.0,
       "width": 1920, "height": 1080, "frames": T, "source": "...",
       "keypoints": [[[x, y, c] * 17] * T]}

  ``width``/``height`` may be null. ``frames`` must equal the number of rows in ``keypoints``.

Errors are :class:`MoconError` naming the file, the frame and the field.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mocon.body.skeleton import NUM_KEYPOINTS
from mocon.errors import MoconError
from mocon.fileio import atomic_path, read_npz

FORMAT_ID = "mocon-keypoints"
DEFAULT_FPS = 30.0
# OpenPose BODY_25 / COCO-18 index of each COCO-17 keypoint.
BODY25_TO_COCO17: tuple[int, ...] = (0, 16, 15, 18, 17, 5, 2, 6, 3, 7, 4, 12, 9, 13, 10, 14, 11)
COCO18_TO_COCO17: tuple[int, ...] = (0, 15, 14, 17, 16, 5, 2, 6, 3, 7, 4, 11, 8, 12, 9, 13, 10)


@dataclass
class KeypointTrack:
    keypoints: np.ndarray  # (T, 17, 3): x, y pixels, confidence
    fps: float = DEFAULT_FPS
    width: int | None = None
    height: int | None = None
    source: str = field(default="<memory>", compare=False)

    def __post_init__(self) -> None:
        self.keypoints = np.asarray(self.keypoints, dtype=np.float64)
        src = self.source
        k = self.keypoints
        if k.ndim != 3 or k.shape[1:] != (NUM_KEYPOINTS, 3):
            raise MoconError(f"{src}: field 'keypoints' must be (T, {NUM_KEYPOINTS}, 3), got {k.shape}")
        if k.shape[0] < 1:
            raise MoconError(f"{src}: field 'keypoints' has no frames")
        bad = ~np.isfinite(k.reshape(k.shape[0], -1)).all(axis=1)
        if bad.any():
            raise MoconError(f"{src}: field 'keypoints' is not finite at frame {int(np.argmax(bad))}")
        conf = k[..., 2]
        if (conf < 0).any() or (conf > 1 + 1e-6).any():
            f = int(np.argmax(((conf < 0) | (conf > 1 + 1e-6)).any(axis=1)))
            raise MoconError(f"{src}: field 'keypoints' confidence outside [0, 1] at frame {f}")
        if not (isinstance(self.fps, (int, float)) and math.isfinite(self.fps) and self.fps > 0):
            raise MoconError(f"{src}: field 'fps' must be a positive number, got {self.fps!r}")
        self.fps = float(self.fps)
        for name in ("width", "height"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and v > 0 and float(v).is_integer()):
                raise MoconError(f"{src}: field '{name}' must be a positive integer or null, got {v!r}")
            if v is not None:
                setattr(self, name, int(v))

    @property
    def num_frames(self) -> int:
        return int(self.keypoints.shape[0])

    def slice(self, start: int, stop: int) -> KeypointTrack:
        """Frames ``start`` to ``stop - 1``."""
        return KeypointTrack(self.keypoints[start:stop], self.fps, self.width, self.height, self.source)

    def seen_span(self, max_gap: float, min_keypoints: int, min_confidence: float) -> tuple[int, int]:
        """``(start, stop)``: the longest stretch of frames in which the person is seen (at least
        ``min_keypoints`` keypoints of confidence ``min_confidence``), bridging gaps of at most
        ``max_gap`` seconds: a person who leaves the view or stays hidden longer than that cannot be
        fitted through it (nothing says where they went or how). ``(0, 0)`` if no frame is seen."""
        seen = np.flatnonzero((self.keypoints[..., 2] >= min_confidence).sum(axis=1) >= min_keypoints)
        if seen.size == 0:
            return 0, 0
        breaks = np.flatnonzero(np.diff(seen) - 1 > max_gap * self.fps)
        starts = np.concatenate([[seen[0]], seen[breaks + 1]])
        stops = np.concatenate([seen[breaks], [seen[-1]]]) + 1
        best = int(np.argmax(stops - starts))  # the first of the longest
        return int(starts[best]), int(stops[best])


def number_key(name: str) -> tuple:
    """Sort key: the last number in a name (``frame_000012_keypoints.json`` -> 12), then the name."""
    nums = re.findall(r"\d+", Path(name).stem)
    return (int(nums[-1]) if nums else math.inf, name)


def _load_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MoconError(f"{path}: not a readable JSON file ({exc})") from None


def _kp17(values: Any, src: str, frame: int | str, fieldname: str, layout: str = "coco17") -> np.ndarray:
    """(17, 3) from a flat list, checking its length and values."""
    sizes = {"coco17": 51, "body25": 75, "coco18": 54}
    if not isinstance(values, list) or (layout != "openpose" and len(values) != sizes[layout]):
        n = len(values) if isinstance(values, list) else type(values).__name__
        raise MoconError(
            f"{src}: frame {frame}: field '{fieldname}' must have {sizes[layout]} numbers, got {n}"
        )
    if layout == "openpose" and len(values) not in (75, 54):
        raise MoconError(
            f"{src}: frame {frame}: field '{fieldname}' must have 75 (BODY_25) or 54 (COCO-18) numbers, "
            f"got {len(values)}"
        )
    try:
        arr = np.asarray(values, dtype=np.float64).reshape(-1, 3)
    except (TypeError, ValueError):
        raise MoconError(f"{src}: frame {frame}: field '{fieldname}' holds non-numbers") from None
    if not np.isfinite(arr).all():
        raise MoconError(f"{src}: frame {frame}: field '{fieldname}' is not finite")
    if arr.shape[0] == 25:
        arr = arr[list(BODY25_TO_COCO17)]
    elif arr.shape[0] == 18:
        arr = arr[list(COCO18_TO_COCO17)]
    arr[arr[:, 2] <= 0] = 0.0
    return arr


def read_alphapose(path: str | os.PathLike[str], fps: float | None = None, person: int | None = None):
    """An AlphaPose result JSON as one track (see the module docstring)."""
    p = Path(path)
    data = _load_json(p)
    if not isinstance(data, list) or not data:
        raise MoconError(f"{p}: an AlphaPose file must be a non-empty list of detections")
    for i, det in enumerate(data):
        if not isinstance(det, dict) or "image_id" not in det or "keypoints" not in det:
            raise MoconError(f"{p}: detection {i}: fields 'image_id' and 'keypoints' are required")
    images = sorted({str(d["image_id"]) for d in data}, key=number_key)
    numbered = all(re.findall(r"\d+", Path(n).stem) for n in images)
    if numbered:
        first = number_key(images[0])[0]
        frame_of = {n: number_key(n)[0] - first for n in images}
        t = max(frame_of.values()) + 1
    else:
        frame_of = {n: i for i, n in enumerate(images)}
        t = len(images)
    has_idx = all("idx" in d for d in data)
    if person is None and has_idx:
        person = Counter(_idx(d["idx"]) for d in data).most_common(1)[0][0]
    kps = np.zeros((t, NUM_KEYPOINTS, 3))
    best = np.full(t, -np.inf)
    for d in data:
        f = frame_of[str(d["image_id"])]
        arr = _kp17(d["keypoints"], str(p), f"{f} (image {str(d['image_id'])!r})", "keypoints")
        if person is not None and has_idx and _idx(d["idx"]) != person:
            continue
        score = float(d.get("score", arr[:, 2].sum()))
        if score > best[f]:
            best[f], kps[f] = score, arr
    kps[..., 2] = np.clip(kps[..., 2], 0.0, 1.0)
    return KeypointTrack(kps, DEFAULT_FPS if fps is None else fps, source=str(p))


def _idx(v: Any) -> int:
    """AlphaPose ``idx`` is an int, or a list with one int when tracking is on."""
    while isinstance(v, list) and v:
        v = v[0]
    return int(v) if isinstance(v, (int, float)) else -1


def read_openpose(path: str | os.PathLike[str], fps: float | None = None) -> KeypointTrack:
    """OpenPose per-frame JSON (a folder of ``*_keypoints.json`` or one file) as one track."""
    p = Path(path)
    files = sorted(p.glob("*_keypoints.json"), key=lambda f: number_key(f.name)) if p.is_dir() else [p]
    if not files:
        raise MoconError(f"{p}: no *_keypoints.json files in the folder")
    kps = np.zeros((len(files), NUM_KEYPOINTS, 3))
    for f, file in enumerate(files):
        data = _load_json(file)
        people = data.get("people") if isinstance(data, dict) else None
        if not isinstance(people, list):
            raise MoconError(f"{file}: frame {f}: field 'people' must be a list")
        best = -np.inf
        for person in people:
            if not isinstance(person, dict) or "pose_keypoints_2d" not in person:
                raise MoconError(f"{file}: frame {f}: field 'pose_keypoints_2d' missing")
            arr = _kp17(person["pose_keypoints_2d"], str(file), f, "pose_keypoints_2d", "openpose")
            if arr[:, 2].sum() > best:
                best, kps[f] = arr[:, 2].sum(), arr
    kps[..., 2] = np.clip(kps[..., 2], 0.0, 1.0)
    return KeypointTrack(kps, DEFAULT_FPS if fps is None else fps, source=str(p))


def read_coco(path: str | os.PathLike[str], fps: float | None = None) -> KeypointTrack:
    """A COCO keypoint JSON (``images`` + ``annotations``) as one track."""
    p = Path(path)
    data = _load_json(p)
    if not isinstance(data, dict) or not isinstance(data.get("annotations"), list):
        raise MoconError(f"{p}: field 'annotations' must be a list")
    if not isinstance(data.get("images"), list) or not data["images"]:
        raise MoconError(f"{p}: field 'images' must be a non-empty list (it orders the frames)")
    images = data["images"]
    for i, im in enumerate(images):
        if not isinstance(im, dict) or "id" not in im:
            raise MoconError(f"{p}: image {i}: field 'id' missing")
    images = sorted(images, key=lambda im: number_key(str(im.get("file_name", im["id"]))))
    frame_of = {im["id"]: f for f, im in enumerate(images)}
    kps = np.zeros((len(images), NUM_KEYPOINTS, 3))
    best = np.full(len(images), -np.inf)
    for a, ann in enumerate(data["annotations"]):
        if not isinstance(ann, dict) or ann.get("image_id") not in frame_of:
            iid = ann.get("image_id") if isinstance(ann, dict) else None
            raise MoconError(f"{p}: annotation {a}: field 'image_id' {iid!r} is not in 'images'")
        f = frame_of[ann["image_id"]]
        arr = _kp17(ann.get("keypoints"), str(p), f, "keypoints")
        flags = arr[:, 2]
        if np.isin(flags, (0.0, 1.0, 2.0)).all():
            arr[:, 2] = (flags > 0).astype(np.float64)
        score = float(ann.get("score", (arr[:, 2] > 0).sum()))
        if score > best[f]:
            best[f], kps[f] = score, arr
    w, h = images[0].get("width"), images[0].get("height")
    return KeypointTrack(kps, DEFAULT_FPS if fps is None else fps, width=w, height=h, source=str(p))


def read_kp_json(path: str | os.PathLike[str]) -> KeypointTrack:
    """Our ``kp.json`` (see the module docstring)."""
    p = Path(path)
    data = _load_json(p)
    if not isinstance(data, dict) or data.get("format") != FORMAT_ID:
        raise MoconError(f"{p}: field 'format' must be {FORMAT_ID!r}")
    if data.get("layout", "coco17") != "coco17":
        raise MoconError(f"{p}: field 'layout' must be 'coco17', got {data.get('layout')!r}")
    rows = data.get("keypoints")
    if not isinstance(rows, list):
        raise MoconError(f"{p}: field 'keypoints' must be a list of frames")
    claimed = data.get("frames", len(rows))
    if not isinstance(claimed, int) or claimed != len(rows):
        raise MoconError(f"{p}: field 'frames' claims {claimed!r} frames, field 'keypoints' has {len(rows)}")
    for f, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != NUM_KEYPOINTS:
            n = len(row) if isinstance(row, list) else type(row).__name__
            raise MoconError(
                f"{p}: frame {f}: field 'keypoints' must have {NUM_KEYPOINTS} keypoints, got {n}"
            )
        for k, kp in enumerate(row):
            if not isinstance(kp, list) or len(kp) != 3:
                raise MoconError(f"{p}: frame {f}: field 'keypoints' keypoint {k} must be [x, y, confidence]")
    try:
        arr = np.asarray(rows, dtype=np.float64).reshape(len(rows), NUM_KEYPOINTS, 3)
    except (TypeError, ValueError):
        raise MoconError(f"{p}: field 'keypoints' holds non-numbers") from None
    return KeypointTrack(
        arr, data.get("fps", DEFAULT_FPS), width=data.get("width"), height=data.get("height"), source=str(p)
    )


def write_kp_json(path: str | os.PathLike[str], track: KeypointTrack) -> None:
    """Write ``track`` as our ``kp.json``, atomically."""
    doc = {
        "format": FORMAT_ID,
        "version": 1,
        "layout": "coco17",
        "fps": track.fps,
        "width": track.width,
        "height": track.height,
        "frames": track.num_frames,
        "source": track.source,
        "keypoints": np.round(track.keypoints, 4).tolist(),
    }
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(doc, separators=(",", ":")))


def read_keypoint_array(path: str | os.PathLike[str], fps: float | None = None) -> KeypointTrack:
    """An ``.npy`` array (T, 17, 3) of x, y, confidence, or an ``.npz`` with ``keypoints`` (T, 17, 3), or
    (T, 17, 2) with ``confidence`` (T, 17), and optional ``fps``, ``width``, ``height``."""
    p = Path(path)
    if p.suffix == ".npy":
        try:
            data = {"keypoints": np.load(p, allow_pickle=False)}
        except (OSError, ValueError) as exc:
            raise MoconError(f"{p}: not a readable npy file ({exc})") from None
    else:
        data = read_npz(p)
    if "keypoints" not in data:
        raise MoconError(f"{p}: missing field 'keypoints'")
    kp = np.asarray(data["keypoints"], dtype=np.float64)
    if kp.ndim == 3 and kp.shape[-1] == 2:
        if "confidence" not in data:
            raise MoconError(f"{p}: field 'keypoints' is (T, 17, 2): it needs a field 'confidence' (T, 17)")
        conf = np.asarray(data["confidence"], dtype=np.float64)
        if conf.shape != kp.shape[:2]:
            raise MoconError(f"{p}: field 'confidence' must be {kp.shape[:2]}, got {conf.shape}")
        kp = np.concatenate([kp, conf[..., None]], axis=-1)
    size = {k: int(data[k]) for k in ("width", "height") if k in data}
    rate = fps if fps is not None else float(data["fps"]) if "fps" in data else DEFAULT_FPS
    return KeypointTrack(kp, rate, size.get("width"), size.get("height"), source=str(p))


def read_keypoints(path: str | os.PathLike[str], fps: float | None = None) -> KeypointTrack:
    """Read any supported keypoint file or OpenPose folder, choosing the reader from its content."""
    p = Path(path)
    if p.is_dir():
        return read_openpose(p, fps)
    if not p.is_file():
        raise MoconError(f"{p}: no such file or folder")
    if p.suffix in (".npz", ".npy"):
        return read_keypoint_array(p, fps)
    data = _load_json(p)
    if isinstance(data, list):
        return read_alphapose(p, fps)
    if isinstance(data, dict):
        if data.get("format") == FORMAT_ID:
            track = read_kp_json(p)
            if fps is not None:
                track = KeypointTrack(track.keypoints, fps, track.width, track.height, track.source)
            return track
        if "annotations" in data:
            return read_coco(p, fps)
        if "people" in data:
            return read_openpose(p, fps)
    raise MoconError(f"{p}: not a known keypoint format (AlphaPose, OpenPose, COCO or {FORMAT_ID})")
