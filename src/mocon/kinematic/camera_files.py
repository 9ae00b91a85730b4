"""The camera files people have: a pinhole :class:`~mocon.kinematic.camera.Camera` and its lens distortion.

Formats, told apart by the suffix (and a JSON file by its fields):

* **ours** (``.json``): the fields of :mod:`mocon.kinematic.camera` (``K`` or ``fx``/``fy``/``cx``/``cy``,
  ``R``, ``t``, ``width``, ``height``) and optionally ``distortion`` (OpenCV coefficients, below).
* **OpenCV** (``cv2.FileStorage`` YAML / XML / JSON, as ``calibrateCamera``'s sample programs write it):
  ``camera_matrix`` (3x3), ``distortion_coefficients``, ``image_width``, ``image_height``, optionally
  ``fisheye_model`` (0/1) and the pose as ``rvec`` / ``tvec`` (Rodrigues vector, translation) or
  ``R`` / ``t``. The sample programs' bookkeeping (:data:`OPENCV_METADATA`: calibration time, board,
  flags, reprojection errors, the per-view board poses and points) carries no camera of the scene and is
  not read; any other field is an error.
* **Anipose / Pose2Sim** (``.toml``): one table per camera with ``name``, ``size`` ([width, height]),
  ``matrix``, ``distortions``, ``rotation`` (Rodrigues vector), ``translation`` and optionally
  ``fisheye``; the ``[metadata]`` table is skipped. ``PATH#NAME`` picks a camera by its table key or its
  ``name`` (needed when the file holds several).

Pose: world -> camera, ``x_c = R X + t``; a Rodrigues vector ``r`` gives ``R = exp([r]_x)`` (rotation by
``|r|`` about ``r / |r|``; scipy's ``Rotation.from_rotvec``). The fit's world is Z up in metres with the
ground at ``z = 0`` (Pose2Sim's convention; an Anipose or OpenCV board frame must be expressed so, in
metres: a camera centre further than :data:`MAX_CAMERA_DISTANCE_M` from the origin is refused as a
unit error). A file without a pose (an intrinsics-only calibration) gets the default pose of
:meth:`Camera.default_for_image`: level, 1 m above the ground.

Distortion: OpenCV's model on normalised coordinates ``(x, y) = (X/Z, Y/Z)``, ``r^2 = x^2 + y^2``,

    x' = x (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
         + s1 r^2 + s2 r^4      (y' alike with p1, p2 swapped and s3, s4; tx, ty tilt the sensor)

with the coefficients in OpenCV's order ``k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4 [tx ty]]]]`` (4, 5, 8,
12 or 14 numbers), or the fisheye model ``theta_d = theta (1 + k1 theta^2 + .. + k4 theta^8)`` (4
numbers). The fit and the tracker are pinhole, so the keypoints are undistorted before them
(:meth:`CalibratedCamera.undistort`: ``cv2.undistortPoints`` iterated to convergence, re-projected with
``K`` so the result is in pixels of the same pinhole camera). OpenCV (``opencv-contrib-python``, the
``detect`` extra) is needed for OpenCV files and for undistortion only.
"""

from __future__ import annotations

import json
import os
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from mocon.errors import MoconError, refuse_unknown_fields
from mocon.formats.keypoints import KeypointTrack
from mocon.kinematic.camera import Camera

# Numbers of coefficients OpenCV's standard distortion model takes; the fisheye model takes 4.
OPENCV_DISTORTION_SIZES = (4, 5, 8, 12, 14)
FISHEYE_DISTORTION_SIZE = 4
# A camera centre further than this from the world origin (metres) is taken for a unit error.
MAX_CAMERA_DISTANCE_M = 100.0
# Undistortion: iterations and convergence threshold of cv2.undistortPoints (normalised coordinates).
UNDISTORT_ITERATIONS = 100
UNDISTORT_EPS = 1e-12

OURS_DISTORTION = "distortion"
OPENCV_FIELDS = ("camera_matrix", "distortion_coefficients", "image_width", "image_height",
                 "fisheye_model", "rvec", "tvec", "R", "t")  # fmt: skip
# Written by OpenCV's calibration samples (samples/cpp/calibration.cpp, the camera_calibration
# tutorial); none of them describes the camera in the scene.
OPENCV_METADATA = ("calibration_time", "nframes", "nr_of_frames", "board_width", "board_height",
                   "square_size", "aspectRatio", "fix_aspect_ratio", "flags", "avg_reprojection_error",
                   "per_view_reprojection_errors", "extrinsic_parameters", "image_points",
                   "grid_points")  # fmt: skip
TOML_FIELDS = ("name", "size", "matrix", "distortions", "rotation", "translation", "fisheye")
TOML_METADATA_TABLE = "metadata"


@dataclass(frozen=True)
class CalibratedCamera:
    """A pinhole camera and the lens distortion of the images it saw (OpenCV coefficients)."""

    camera: Camera
    distortion: np.ndarray  # (n,) OpenCV coefficients (module docstring); empty: none
    fisheye: bool = False
    source: str = "camera"

    @property
    def distorted(self) -> bool:
        """Whether any distortion coefficient is non-zero."""
        return bool(np.any(self.distortion != 0.0))

    def undistort(self, pixels: np.ndarray) -> np.ndarray:
        """(..., 2) observed pixels -> (..., 2) pixels of the pinhole camera ``self.camera``."""
        uv = np.asarray(pixels, dtype=np.float64)
        if not self.distorted or uv.size == 0:
            return uv.copy()
        cv2 = _cv2(f"{self.source}: undistorting the keypoints")
        src = uv.reshape(-1, 1, 2)
        K, D = self.camera.K, self.distortion.reshape(-1, 1)
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, UNDISTORT_ITERATIONS, UNDISTORT_EPS)
        if self.fisheye:
            out = cv2.fisheye.undistortPoints(src, K, D, R=None, P=K, criteria=crit)
        else:
            out = cv2.undistortPoints(src, K, D, R=None, P=K, criteria=crit)
        return out.reshape(uv.shape)

    def undistort_track(self, track: KeypointTrack) -> KeypointTrack:
        """The track with its detected keypoints (confidence > 0) undistorted, the missing ones kept."""
        if not self.distorted:
            return track
        kp = track.keypoints.copy()
        seen = kp[..., 2] > 0
        kp[seen, :2] = self.undistort(kp[seen, :2])
        bad = ~np.isfinite(kp).reshape(len(kp), -1).all(axis=1)
        if bad.any():
            frame = int(np.argmax(bad))
            raise MoconError(f"{self.source}: undistorting {track.source} failed at frame {frame}")
        return replace(track, keypoints=kp)


def _cv2(purpose: str) -> Any:
    try:
        import cv2
    except ImportError:
        raise MoconError(f"{purpose} needs OpenCV: pip install 'mocon[detect]'") from None
    return cv2


# ------------------------------------------------------------------------------------------ entry
def split_camera_spec(spec: str | os.PathLike[str]) -> tuple[Path, str | None]:
    """``PATH`` or ``PATH#NAME`` -> (path, camera name or None); a file whose name has a ``#`` wins."""
    text = os.fspath(spec)
    if "#" in text and not Path(text).is_file():
        path, name = text.rsplit("#", 1)
        return Path(path), name or None
    return Path(text), None


def load_camera(spec: str | os.PathLike[str], image_size: tuple[int, int] | None = None) -> CalibratedCamera:
    """Read a camera file of any format above (``PATH#NAME`` picks a camera of an Anipose file).

    ``image_size`` (width, height of the images the keypoints come from) stands in for a size the file
    does not give; where it gives one, the two must agree.
    """
    path, name = split_camera_spec(spec)
    src = str(path)
    if not path.is_file():
        raise MoconError(f"{src}: no such file")
    suffix = path.suffix.lower()
    if name is not None and suffix != ".toml":
        raise MoconError(f"{src}#{name}: only an Anipose / Pose2Sim .toml file holds named cameras")
    if suffix == ".toml":
        cal = _read_toml(path, name)
    elif suffix in (".yml", ".yaml", ".xml"):
        cal = _read_opencv(path, image_size)
    elif suffix == ".json":
        data = _read_json(path)
        if isinstance(data, dict) and any(k in data for k in ("camera_matrix", "distortion_coefficients")):
            cal = _read_opencv(path, image_size)
        else:
            cal = _read_ours(data, src)
    else:
        raise MoconError(f"{src}: unknown camera file type {suffix!r} (.json, .yml/.yaml/.xml, .toml)")
    if image_size is not None and all(image_size):
        got, want = (cal.camera.width, cal.camera.height), tuple(int(v) for v in image_size)
        if got != want:
            raise MoconError(f"{src}: the camera's image size {got[0]}x{got[1]} is not the keypoints' "
                             f"{want[0]}x{want[1]} (field 'size' / 'width', 'height')")  # fmt: skip
    distance = float(np.linalg.norm(cal.camera.center))
    if distance > MAX_CAMERA_DISTANCE_M:
        raise MoconError(f"{src}: the camera centre is {distance:.0f} m from the world origin: the "
                         "translation must be in metres (Anipose writes the board's unit)")  # fmt: skip
    return cal


def camera_for_track(spec: str | os.PathLike[str], track: KeypointTrack) -> tuple[Camera, KeypointTrack]:
    """The pinhole camera of a camera file and ``track`` undistorted for it (image sizes checked)."""
    size = (track.width, track.height) if track.width and track.height else None
    cal = load_camera(spec, image_size=size)
    return cal.camera, cal.undistort_track(track)


# ----------------------------------------------------------------------------------------- helpers
def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MoconError(f"{path}: not a readable JSON file ({exc})") from None


def _array(value: Any, src: str, field: str, shapes: tuple[tuple[int, ...], ...]) -> np.ndarray:
    """``value`` as a float array of one of ``shapes`` (flattened to the first shape's rank if 1-D)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise MoconError(f"{src}: field {field!r} is not an array of numbers") from None
    for shape in shapes:
        if len(shape) == 1 and arr.size == shape[0]:
            arr = arr.reshape(shape)
        if arr.shape == shape:
            if not np.isfinite(arr).all():
                raise MoconError(f"{src}: field {field!r} is not finite")
            return arr
    want = " or ".join(map(str, shapes))
    raise MoconError(f"{src}: field {field!r} must have shape {want}, got {arr.shape}")


def _distortion(value: Any, src: str, field: str, fisheye: bool) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64).reshape(-1) if value is not None else np.zeros(0)
    sizes = (FISHEYE_DISTORTION_SIZE,) if fisheye else OPENCV_DISTORTION_SIZES
    if arr.size and arr.size not in sizes:
        model = "the fisheye model" if fisheye else "OpenCV's model"
        raise MoconError(f"{src}: field {field!r} has {arr.size} coefficients; {model} takes {sizes}")
    if not np.isfinite(arr).all():
        raise MoconError(f"{src}: field {field!r} is not finite")
    return arr


def _rotation(rvec: Any, R: Any, src: str, rvec_name: str, R_name: str = "R") -> np.ndarray | None:
    """The rotation matrix from a Rodrigues vector and/or a matrix (both given: they must agree)."""
    mats = []
    if rvec is not None:
        mats.append(Rotation.from_rotvec(_array(rvec, src, rvec_name, ((3,),))).as_matrix())
    if R is not None:
        mats.append(_array(R, src, R_name, ((3, 3),)))
    if len(mats) == 2 and not np.allclose(mats[0], mats[1], atol=1e-6):
        raise MoconError(f"{src}: fields {rvec_name!r} and {R_name!r} give different rotations")
    return mats[0] if mats else None


def _posed(K: np.ndarray, R: np.ndarray | None, t: np.ndarray | None, size: tuple[int, int], src: str,
           names: tuple[str, str]) -> Camera:  # fmt: skip
    """The camera with pose (R, t) (``names``: their fields), or the default pose when neither is given."""
    if (R is None) != (t is None):
        absent = names[0] if R is None else names[1]
        raise MoconError(f"{src}: field {absent!r} is missing (a pose needs {names[0]!r} and {names[1]!r})")
    width, height = size
    if R is None:
        pose = Camera.default_for_image(width, height)
        R, t = pose.R, pose.t
    fields = {"width": width, "height": height, "K": K.tolist(), "R": R.tolist(), "t": t.tolist()}
    return Camera.from_dict(fields, source=src)


def _read_ours(data: Any, src: str) -> CalibratedCamera:
    """Our JSON: :meth:`Camera.from_dict`'s fields and an optional ``distortion``."""
    fields = dict(data) if isinstance(data, dict) else data
    dist = fields.pop(OURS_DISTORTION, None) if isinstance(fields, dict) else None
    camera = Camera.from_dict(fields, source=src)
    return CalibratedCamera(camera, _distortion(dist, src, OURS_DISTORTION, False), False, src)


def _node_value(node: Any) -> Any:
    """A cv2.FileNode as numbers, a string, an array (matrices and sequences) or None."""
    if node.isInt() or node.isReal():
        return node.real()
    if node.isString():
        return node.string()
    if node.isSeq():
        return [_node_value(node.at(i)) for i in range(node.size())]
    if node.isMap():
        return node.mat()  # an opencv-matrix (None for another map)
    return None


def _read_opencv(path: Path, image_size: tuple[int, int] | None) -> CalibratedCamera:
    cv2 = _cv2(f"{path}: reading an OpenCV calibration file")
    src = str(path)
    try:
        fs = cv2.FileStorage(src, cv2.FILE_STORAGE_READ)
    except cv2.error as exc:
        raise MoconError(f"{src}: not a readable OpenCV FileStorage file ({exc})") from None
    try:
        if not fs.isOpened():
            raise MoconError(f"{src}: not a readable OpenCV FileStorage file")
        keys = list(fs.root().keys())
        refuse_unknown_fields(src, keys, OPENCV_FIELDS + OPENCV_METADATA)
        data = {k: _node_value(fs.getNode(k)) for k in keys if k in OPENCV_FIELDS}
    finally:
        fs.release()
    if "camera_matrix" not in data:
        raise MoconError(f"{src}: missing field 'camera_matrix'")
    K = _array(data["camera_matrix"], src, "camera_matrix", ((3, 3),))
    fisheye = bool(data.get("fisheye_model") or 0)
    dist = _distortion(data.get("distortion_coefficients"), src, "distortion_coefficients", fisheye)
    if ("image_width" in data) != ("image_height" in data):
        absent = "image_height" if "image_width" in data else "image_width"
        raise MoconError(f"{src}: field {absent!r} is missing")
    if "image_width" in data:
        size = (int(data["image_width"]), int(data["image_height"]))
    elif image_size is not None and all(image_size):
        size = (int(image_size[0]), int(image_size[1]))
    else:
        raise MoconError(f"{src}: missing fields 'image_width', 'image_height' (and no image size known)")
    R = _rotation(data.get("rvec"), data.get("R"), src, "rvec")
    tvec, t = data.get("tvec"), data.get("t")
    tv = [_array(v, src, n, ((3,),)) for v, n in ((tvec, "tvec"), (t, "t")) if v is not None]
    if len(tv) == 2 and not np.allclose(tv[0], tv[1], atol=1e-9):
        raise MoconError(f"{src}: fields 'tvec' and 't' disagree")
    camera = _posed(K, R, tv[0] if tv else None, size, src, ("rvec", "tvec"))
    return CalibratedCamera(camera, dist, fisheye, src)


def _read_toml(path: Path, name: str | None) -> CalibratedCamera:
    src = str(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise MoconError(f"{src}: not a readable TOML file ({exc})") from None
    cams = {k: v for k, v in data.items() if k != TOML_METADATA_TABLE}
    for key, table in cams.items():
        if not isinstance(table, dict):
            raise MoconError(f"{src}: field {key!r} is not a camera table")
    names = {key: str(table.get("name", key)) for key, table in cams.items()}
    listed = ", ".join(names.values()) or "none"
    if name is None:
        if len(cams) != 1:
            raise MoconError(f"{src}: {len(cams)} cameras ({listed}): pick one as {src}#NAME")
        key = next(iter(cams))
    else:
        hits = [k for k in cams if name in (k, names[k])]
        if len(hits) != 1:
            how_many = "no" if not hits else "more than one"
            raise MoconError(f"{src}: {how_many} camera {name!r} (cameras: {listed})")
        key = hits[0]
    table, where = cams[key], f"{src}#{names[key]}"
    refuse_unknown_fields(where, table, TOML_FIELDS)
    missing = [k for k in ("size", "matrix") if k not in table]
    if missing:
        raise MoconError(f"{where}: missing field(s) {', '.join(map(repr, missing))}")
    size = _array(table["size"], where, "size", ((2,),))
    if (size <= 0).any() or (size != np.round(size)).any():
        raise MoconError(f"{where}: field 'size' must be two positive whole numbers, got {size.tolist()}")
    fisheye = table.get("fisheye", False)
    if not isinstance(fisheye, bool):
        raise MoconError(f"{where}: field 'fisheye' must be true or false, got {fisheye!r}")
    K = _array(table["matrix"], where, "matrix", ((3, 3),))
    dist = _distortion(table.get("distortions"), where, "distortions", fisheye)
    R = _rotation(table.get("rotation"), None, where, "rotation")
    t = _array(table["translation"], where, "translation", ((3,),)) if "translation" in table else None
    camera = _posed(K, R, t, (int(size[0]), int(size[1])), where, ("rotation", "translation"))
    return CalibratedCamera(camera, dist, fisheye, where)

