"""Rendered MP4 of a capture: reference and physical motion side by side, optionally over the video.

Rendering is MuJoCo's offscreen :class:`mujoco.Renderer`, in software on a machine without a GPU:
Debian's ``libegl1`` + ``libgl1-mesa-dri`` with ``MUJOCO_GL=egl`` (Mesa's llvmpipe behind EGL), or
``libosmesa6`` with ``MUJOCO_GL=osmesa``. MuJoCo reads ``MUJOCO_GL`` once, when it is first imported;
when it was imported without it and there is no display (so its default, GLFW, cannot open a
window), :func:`ensure_gl` switches the renderer to EGL, else OSMesa, whichever works.

Frames. Every output frame is panels of ``width`` x ``height`` pixels put side by side:

* without video: ``[reference | physical]``: the kinematic reference alone (blue), then the simulated
  character (orange) with the reference as a translucent ghost, so tracking errors show;
* with video: ``[video | reference | physical]``: first the video frame with the physical character
  rendered through the capture camera (:class:`mocon.kinematic.camera.Camera`: intrinsics ``K``,
  world->camera ``R``, ``t``) and alpha-blended over it where the character covers the picture (a
  segmentation pass gives the mask; the terrain still occludes it). That panel keeps the video's
  aspect ratio at the panel height.

The 3D panels use a tracking camera: MuJoCo's free camera looking at the character's root, smoothed by
a centred moving average over ``track_window`` seconds (so the camera does not shake with the
pelvis), at a fixed azimuth/elevation/distance. Both characters are the same MJCF model posed
kinematically by setting ``qpos`` (the motion's poses through :func:`mocon.sim.state.pose_to_q`); the
ghost is the reference's geoms added to the physical scene (``mjv_addGeoms``) and recoloured.

Timeline. Both motions are resampled to ``fps`` (default: the reference's); the video is ``max`` of
their lengths (the shorter one holds its last frame; a physical motion that ended early, a failed
track, is labelled so in its panels), cut to the time the video covers when one is
given. Video frames are matched by time: video frame ``k`` is at ``k / video_fps`` (the file's frame
rate, or ``fps`` for frames given as arrays), and output frame ``i`` at ``i / fps`` shows the latest
video frame at or before that time (so both start together). The MP4 is H.264 (``yuv420p``,
even sizes) written through PyAV, which ships its own FFmpeg; it is written atomically (a failed or
interrupted render leaves no file). A progress bar (tqdm, stderr) counts the frames.
"""

from __future__ import annotations

import ctypes.util
import importlib
import os
import sys
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from mocon.errors import MoconError
from mocon.fileio import atomic_path
from mocon.kinematic.camera import Camera
from mocon.motion import Motion

PHYSICAL_RGBA = (0.90, 0.52, 0.20, 1.0)
REFERENCE_RGBA = (0.25, 0.50, 0.95, 1.0)
GHOST_ALPHA = 0.35
GHOST_SHRINK = 0.96
_BACKENDS = ("egl", "osmesa")


# ------------------------------------------------------------------------------------------------ GL
def ensure_gl() -> str:
    """Make sure MuJoCo's offscreen renderer has a usable OpenGL backend; returns its name.

    ``MUJOCO_GL`` set to ``egl`` or ``osmesa`` before MuJoCo was imported is used as it is. Otherwise,
    without a display, the renderer's context class is switched to the first of EGL and OSMesa that can
    make a context. Raises :class:`MoconError` naming the Debian packages when none can.
    """
    from mujoco.rendering.classic import gl_context

    chosen = str(getattr(gl_context, "_MUJOCO_GL", "")).lower()
    if chosen in _BACKENDS or chosen in ("glx", "wgl", "cgl"):
        return chosen
    if os.environ.get("DISPLAY") and getattr(gl_context, "GLContext", None) is not None:
        return chosen or "glfw"
    errors = []
    order = _BACKENDS if ctypes.util.find_library("EGL") else _BACKENDS[::-1]
    for name in order:
        if "OpenGL" not in sys.modules:  # PyOpenGL picks its platform once, at its first import
            os.environ["PYOPENGL_PLATFORM"] = name
        try:
            mod = importlib.import_module(f"mujoco.{name}")
            ctx = mod.GLContext(16, 16)
            ctx.make_current()
            ctx.free()
        except Exception as exc:  # noqa: BLE001 - any failure means "try the next backend"
            errors.append(f"{name}: {exc}")
            continue
        gl_context.GLContext = mod.GLContext
        os.environ.setdefault("MUJOCO_GL", name)
        return name
    raise MoconError(
        "no software OpenGL for MuJoCo's renderer: install Debian's libegl1 and libgl1-mesa-dri "
        "(MUJOCO_GL=egl) or libosmesa6 (MUJOCO_GL=osmesa) [" + "; ".join(errors) + "]"
    )


# ------------------------------------------------------------------------------------------- video io
@dataclass(frozen=True)
class VideoInfo:
    frames: int
    width: int
    height: int
    fps: float


def _open_av(path: str | os.PathLike[str], mode: str = "r"):
    import av

    try:
        return av.open(str(path), mode=mode)
    except (av.error.FFmpegError, OSError) as exc:
        raise MoconError(f"{path}: not a readable video ({exc})") from None


def video_info(path: str | os.PathLike[str]) -> VideoInfo:
    """Frame count, size and frame rate of a video file (frames counted by decoding when the
    container does not say)."""
    if not Path(path).is_file():
        raise MoconError(f"{path}: no such file")
    with _open_av(path) as container:
        if not container.streams.video:
            raise MoconError(f"{path}: no video stream")
        stream = container.streams.video[0]
        frames = int(stream.frames or 0)
        if frames <= 0:
            frames = sum(1 for _ in container.decode(stream))
        rate = stream.average_rate or stream.guessed_rate or 0
        return VideoInfo(frames, int(stream.width), int(stream.height), float(rate))


def read_video(path: str | os.PathLike[str]) -> Iterator[np.ndarray]:
    """The frames of a video file as (H, W, 3) uint8 RGB arrays."""
    if not Path(path).is_file():
        raise MoconError(f"{path}: no such file")
    with _open_av(path) as container:
        if not container.streams.video:
            raise MoconError(f"{path}: no video stream")
        for frame in container.decode(container.streams.video[0]):
            yield frame.to_ndarray(format="rgb24")


def write_mp4(
    path: str | os.PathLike[str],
    frames: Iterable[np.ndarray],
    fps: float,
    *,
    crf: int = 20,
    preset: str = "veryfast",
) -> int:
    """Encode (H, W, 3) uint8 RGB frames (all one size, even width and height) as H.264 MP4,
    atomically. Returns the number of frames written; no frames is an error (and no file)."""
    import av

    if not (np.isfinite(fps) and fps > 0):
        raise MoconError(f"video frame rate must be positive, got {fps}")
    rate = Fraction(fps).limit_denominator(1001)
    count = 0
    with atomic_path(path) as tmp:
        container = av.open(str(tmp), mode="w", format="mp4")
        try:
            stream = None
            for img in frames:
                img = np.ascontiguousarray(img, dtype=np.uint8)
                if stream is None:
                    h, w = img.shape[:2]
                    if img.ndim != 3 or img.shape[2] != 3 or w % 2 or h % 2:
                        raise MoconError(f"video frames must be (H, W, 3) with even sizes, got {img.shape}")
                    stream = container.add_stream("libx264", rate=rate)
                    stream.width, stream.height, stream.pix_fmt = w, h, "yuv420p"
                    stream.options = {"crf": str(crf), "preset": preset}
                elif img.shape != (stream.height, stream.width, 3):
                    raise MoconError(
                        f"video frame {count} is {img.shape}, the first was "
                        f"{(stream.height, stream.width, 3)}"
                    )
                for packet in stream.encode(av.VideoFrame.from_ndarray(img, format="rgb24")):
                    container.mux(packet)
                count += 1
            if stream is None:
                raise MoconError(f"{path}: no frames to write")
            for packet in stream.encode():
                container.mux(packet)
        finally:
            container.close()
    return count


# --------------------------------------------------------------------------------------- the scene
def motion_qpos(motion: Motion, character: Any, model: mujoco.MjModel) -> np.ndarray:
    """(T, nq) MuJoCo configurations of the character posed kinematically by ``motion``."""
    from mocon.sim.state import STATE_DIM, StateMap, pose_to_q

    smap = StateMap(model)
    states = np.zeros((motion.num_frames, STATE_DIM))
    states[:, : STATE_DIM // 2] = pose_to_q(motion.poses, motion.trans, character.rest_joints[0])
    qpos, _ = smap.to_mujoco(states)
    return qpos


def smooth_track(points: np.ndarray, fps: float, window_s: float) -> np.ndarray:
    """Centred moving average of (T, 3) points over ``window_s`` seconds (edges padded)."""
    pts = np.asarray(points, dtype=np.float64)
    k = max(int(round(window_s * fps)) // 2, 0)
    if k == 0 or pts.shape[0] < 2:
        return pts.copy()
    pad = np.concatenate([np.repeat(pts[:1], k, 0), pts, np.repeat(pts[-1:], k, 0)])
    csum = np.cumsum(np.concatenate([np.zeros((1, pts.shape[1])), pad]), axis=0)
    return (csum[2 * k + 1 :] - csum[: -2 * k - 1]) / (2 * k + 1)


def _render_model(character: Any, terrain: Any, width: int, height: int, antialias: bool) -> mujoco.MjModel:
    """The character's MJCF, with a checker floor, sized offscreen buffer and our colours."""
    from mocon.sim.mjcf import character_mjcf

    spec = mujoco.MjSpec.from_string(character_mjcf(character, terrain))
    spec.add_texture(
        name="mocon_grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        width=256,
        height=256,
        rgb1=[0.62, 0.63, 0.66],
        rgb2=[0.50, 0.51, 0.54],
    )
    spec.add_texture(
        name="mocon_sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        width=64,
        height=64,
        rgb1=[0.78, 0.85, 0.93],
        rgb2=[0.30, 0.36, 0.45],
    )
    mat = spec.add_material(name="mocon_grid", texrepeat=[1, 1], texuniform=True)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "mocon_grid"
    for geom in spec.worldbody.geoms:
        if geom.type == mujoco.mjtGeom.mjGEOM_PLANE:
            geom.material = "mocon_grid"
    spec.visual.global_.offwidth = max(int(width), 64)
    spec.visual.global_.offheight = max(int(height), 64)
    spec.visual.quality.offsamples = 4 if antialias else 0
    spec.visual.map.zfar = 100.0
    model = spec.compile()
    model.geom_rgba[model.geom_bodyid > 0] = PHYSICAL_RGBA
    return model


def _gl_camera_from_pinhole(scene: mujoco.MjvScene, cam: Camera, width: int, height: int) -> None:
    """Replace the scene's camera with the pinhole camera ``cam``, its image scaled to width x height.

    OpenCV camera (x right, y down, z forward) -> GL camera (forward = R's third row, up = minus the
    second); the asymmetric frustum at the near plane ``n`` spans ``x = (u - c_x) n / f_x`` for the
    image edges ``u = 0, W`` and ``y = (c_y - v) n / f_y`` for ``v = 0, H`` (principal point anywhere).
    """
    sx, sy = width / cam.width, height / cam.height
    fx, fy = cam.K[0, 0] * sx, cam.K[1, 1] * sy
    cx, cy = cam.K[0, 2] * sx, cam.K[1, 2] * sy
    near = 0.05
    left, right = -cx / fx * near, (width - cx) / fx * near
    top, bottom = cy / fy * near, -(height - cy) / fy * near
    pos, fwd, up = cam.center, cam.R[2], -cam.R[1]
    for i in range(2):  # both stereo eyes; mono rendering uses their average
        gl = scene.camera[i]
        gl.pos[:] = pos
        gl.forward[:] = fwd
        gl.up[:] = up
        gl.orthographic = 0
        gl.frustum_near = near
        gl.frustum_far = 100.0
        gl.frustum_center = 0.5 * (left + right)
        gl.frustum_width = 0.5 * (right - left)
        gl.frustum_bottom = bottom
        gl.frustum_top = top
    if scene.nlight > 0:  # the headlight sits at the camera
        scene.lights[0].pos[:] = pos
        scene.lights[0].dir[:] = fwd


@dataclass(frozen=True)
class ViewOptions:
    """The tracking camera of the 3D panels (MuJoCo free camera, degrees and metres)."""

    azimuth: float = 120.0
    elevation: float = -12.0
    distance: float = 3.5
    track_window: float = 1.0  # seconds of the root's moving average
    height: float | None = None  # fixed look-at height; None: the smoothed root height


class _Scene:
    """One model, three poses (physical, reference, ghost) and the renderers per panel size."""

    def __init__(self, model: mujoco.MjModel, shadows: bool):
        self.model = model
        self.phys = mujoco.MjData(model)
        self.ref = mujoco.MjData(model)
        self.opt = mujoco.MjvOption()
        self.opt.sitegroup[:] = 0  # joint and touch sites are not for the picture
        self.pert = mujoco.MjvPerturb()
        self.shadows = shadows
        self.char_geoms = np.flatnonzero(model.geom_bodyid > 0)
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}

    def renderer(self, width: int, height: int) -> mujoco.Renderer:
        key = (width, height)
        if key not in self._renderers:
            self._renderers[key] = mujoco.Renderer(self.model, height, width)
        return self._renderers[key]

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()

    def set_pose(self, data: mujoco.MjData, qpos: np.ndarray) -> None:
        data.qpos[:] = qpos
        data.qvel[:] = 0
        mujoco.mj_forward(self.model, data)

    def _flags(self, scene: mujoco.MjvScene) -> None:
        scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(self.shadows)
        scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0

    @staticmethod
    def _recolour(scene: mujoco.MjvScene, start: int, rgba: Sequence[float], shrink: float = 1.0) -> None:
        for i in range(start, scene.ngeom):
            g = scene.geoms[i]
            if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.category == mujoco.mjtCatBit.mjCAT_DYNAMIC:
                g.rgba[:] = rgba
                g.size[:] = np.asarray(g.size) * shrink

    def render_3d(
        self, width: int, height: int, lookat: np.ndarray, view: ViewOptions, which: str
    ) -> np.ndarray:
        """``which`` = "reference" (the reference alone) or "physical" (with the reference's ghost)."""
        r = self.renderer(width, height)
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = lookat
        cam.azimuth, cam.elevation, cam.distance = view.azimuth, view.elevation, view.distance
        if which == "reference":
            r.update_scene(self.ref, cam, self.opt)
            self._recolour(r.scene, 0, REFERENCE_RGBA)
        else:
            r.update_scene(self.phys, cam, self.opt)
            start = r.scene.ngeom
            mujoco.mjv_addGeoms(
                self.model, self.ref, self.opt, self.pert, mujoco.mjtCatBit.mjCAT_DYNAMIC, r.scene
            )
            # the ghost a hair smaller, so that where the two coincide the physical body is in front
            self._recolour(r.scene, start, (*REFERENCE_RGBA[:3], GHOST_ALPHA), shrink=GHOST_SHRINK)
        self._flags(r.scene)
        return r.render()

    def render_overlay(self, frame: np.ndarray, camera: Camera, alpha: float) -> np.ndarray:
        """The physical character through ``camera``, alpha-blended over ``frame`` (H, W, 3)."""
        height, width = frame.shape[:2]
        r = self.renderer(width, height)
        r.update_scene(self.phys, -1, self.opt)
        _gl_camera_from_pinhole(r.scene, camera, width, height)
        self._flags(r.scene)
        rgb = r.render()
        r.enable_segmentation_rendering()
        try:
            seg = r.render()
        finally:
            r.disable_segmentation_rendering()
        mask = (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)) & np.isin(seg[..., 0], self.char_geoms)
        a = (alpha * mask)[..., None]
        return (frame.astype(np.float32) * (1 - a) + rgb.astype(np.float32) * a + 0.5).astype(np.uint8)


# --------------------------------------------------------------------------------------- rendering
def _even(x: float) -> int:
    return max(2, int(round(x / 2.0)) * 2)


def _resize(img: np.ndarray, width: int, height: int) -> np.ndarray:
    if img.shape[1] == width and img.shape[0] == height:
        return img
    from PIL import Image

    return np.asarray(Image.fromarray(img).resize((width, height), Image.Resampling.BILINEAR))


def _label(img: np.ndarray, text: str) -> np.ndarray:
    from PIL import Image, ImageDraw, ImageFont

    pil = Image.fromarray(img)
    draw = ImageDraw.Draw(pil)
    size = max(10, img.shape[0] // 28)
    try:
        font = ImageFont.load_default(size=size)
    except TypeError:  # Pillow without FreeType: the fixed bitmap font
        font = ImageFont.load_default()
    x0, y0, x1, y1 = draw.textbbox((8, 6), text, font=font)
    draw.rectangle((x0 - 4, y0 - 3, x1 + 4, y1 + 3), fill=(0, 0, 0))
    draw.text((8, 6), text, fill=(255, 255, 255), font=font)
    return np.asarray(pil)


def physical_label(i: int, n_physical: int, fps: float, resets: Sequence[int] = ()) -> str:
    """The physical panel's label at output frame ``i``: its time, or, past the physical motion's
    ``n_physical`` frames (a track that failed), when it ended (the panel holds its last pose); for half
    a second from each of the ``resets`` frames (a capture that went on from the reference's state
    there) it says so."""
    if i < n_physical:
        reset = [r for r in resets if r <= i < r + 0.5 * fps]
        note = f"  reset onto the reference at {reset[-1] / fps:.2f} s" if reset else ""
        return f"physical  {i / fps:5.2f} s{note}"
    return f"physical  track ended at {(n_physical - 1) / fps:.2f} s"


def _as_frames(video_frames: Any) -> tuple[Iterator[np.ndarray], int | None, float | None]:
    """(frames, count or None, frame rate or None) of a video file, array or iterable of frames."""
    if isinstance(video_frames, (str, os.PathLike)):
        info = video_info(video_frames)
        return read_video(video_frames), info.frames, (info.fps or None)
    if isinstance(video_frames, np.ndarray):
        if video_frames.ndim != 4 or video_frames.shape[-1] != 3:
            raise MoconError(f"video frames must be (T, H, W, 3), got {video_frames.shape}")
        return iter(video_frames), int(video_frames.shape[0]), None
    n = len(video_frames) if hasattr(video_frames, "__len__") else None
    return iter(video_frames), n, None


@dataclass(frozen=True)
class RenderResult:
    path: Path | None
    frames: int
    width: int
    height: int
    fps: float
    seconds: float  # wall time of rendering and encoding

    @property
    def ms_per_frame(self) -> float:
        return 1000.0 * self.seconds / max(self.frames, 1)


def render_frames(
    character: Any,
    reference: Motion,
    physical: Motion,
    *,
    video_frames: Any = None,
    camera: Camera | None = None,
    fps: float | None = None,
    video_fps: float | None = None,
    terrain: Any = None,
    width: int = 640,
    height: int = 480,
    view: ViewOptions | None = None,
    overlay_alpha: float = 0.65,
    shadows: bool = False,
    antialias: bool = False,
    labels: bool = True,
    max_frames: int | None = None,
    resets: Sequence[int] = (),
) -> tuple[Iterator[np.ndarray], int, tuple[int, int]]:
    """The frames of :func:`render_side_by_side` (module docstring), lazily.

    Returns ``(frames, count, (out_width, out_height))``; ``count`` is ``None`` only for a video given as
    an iterator of unknown length.
    """
    ensure_gl()
    fps = float(reference.fps if fps is None else fps)
    if not (np.isfinite(fps) and fps > 0):
        raise MoconError(f"render frame rate must be positive, got {fps}")
    width, height = _even(width), _even(height)
    view = ViewOptions() if view is None else view
    ref = reference if reference.fps == fps else reference.resample(fps)
    phys = physical if physical.fps == fps else physical.resample(fps)
    n = max(ref.num_frames, phys.num_frames)

    frames_in: Iterator[np.ndarray] | None = None
    vid_w, vfps = 0, fps
    if video_frames is not None:
        frames_in, n_video, file_fps = _as_frames(video_frames)
        vfps = float(video_fps or file_fps or fps)
        if not (np.isfinite(vfps) and vfps > 0):
            raise MoconError(f"video frame rate must be positive, got {vfps}")
        if n_video is not None:  # output frames whose time the video still covers
            n = min(n, int(np.floor((n_video - 1) * fps / vfps + 1e-6)) + 1)
        first = next(frames_in, None)
        if first is None:
            raise MoconError("the video has no frames")
        first = np.asarray(first)
        if camera is None:
            camera = Camera.default_for_image(first.shape[1], first.shape[0])
        vid_w = _even(height * camera.width / camera.height)
        frames_in = _chain(first, frames_in)
    if max_frames is not None:
        n = min(n, int(max_frames))
    out_w = 2 * width + vid_w

    model = _render_model(character, terrain, max(width, vid_w), height, antialias)
    scene = _Scene(model, shadows)
    q_ref, q_phys = motion_qpos(ref, character, model), motion_qpos(phys, character, model)

    def track(q: np.ndarray) -> np.ndarray:
        t = smooth_track(q[:, :3], fps, view.track_window)
        if view.height is not None:
            t[:, 2] = view.height
        return t

    look_ref, look_phys = track(q_ref), track(q_phys)

    def gen() -> Iterator[np.ndarray]:
        vi, frame = -1, None
        try:
            for i in range(n):
                ir, ip = min(i, len(q_ref) - 1), min(i, len(q_phys) - 1)
                scene.set_pose(scene.ref, q_ref[ir])
                scene.set_pose(scene.phys, q_phys[ip])
                panels = []
                if frames_in is not None:
                    want = int(np.floor(i * vfps / fps + 1e-6))  # the video frame shown at i / fps
                    while vi < want:
                        frame = next(frames_in, None)
                        vi += 1
                        if frame is None:
                            return
                    small = _resize(np.asarray(frame, dtype=np.uint8)[..., :3], vid_w, height)
                    img = scene.render_overlay(small, camera, overlay_alpha)
                    tag = "video + physical" + (" (track ended)" if i >= len(q_phys) else "")
                    panels.append(_label(img, tag) if labels else img)
                img = scene.render_3d(width, height, look_ref[ir], view, "reference")
                panels.append(_label(img, "reference (kinematic)") if labels else img)
                img = scene.render_3d(width, height, look_phys[ip], view, "physical")
                panels.append(_label(img, physical_label(i, len(q_phys), fps, resets)) if labels else img)
                yield np.concatenate(panels, axis=1)
        finally:
            scene.close()

    return gen(), n, (out_w, height)


def _chain(first: np.ndarray, rest: Iterator[np.ndarray]) -> Iterator[np.ndarray]:
    yield first
    yield from rest


def render_side_by_side(
    character: Any,
    reference: Motion,
    physical: Motion,
    out_path: str | os.PathLike[str],
    *,
    video_frames: Any = None,
    camera: Camera | None = None,
    fps: float | None = None,
    video_fps: float | None = None,
    terrain: Any = None,
    width: int = 640,
    height: int = 480,
    view: ViewOptions | None = None,
    overlay_alpha: float = 0.65,
    shadows: bool = False,
    antialias: bool = False,
    labels: bool = True,
    max_frames: int | None = None,
    progress: bool = True,
    resets: Sequence[int] = (),
) -> RenderResult:
    """Render the reference and the physical motion of ``character`` (a
    :class:`mocon.character.Character`, on ``terrain``: a :mod:`mocon.sim.terrain` object, None = flat
    floor) side by side into the MP4 ``out_path`` (written atomically).

    ``video_frames``: a video file, a (T, H, W, 3) uint8 array or an iterable of frames, seen by
    ``camera`` (default: :meth:`Camera.default_for_image`); the physical character is blended over
    it in an extra first panel. Video frame ``k`` is at time ``k / video_fps`` (default: the file's
    frame rate, else ``fps``), motion frames at ``i / fps``: each output frame shows the latest
    video frame at its time. ``width`` x ``height`` is the size of one 3D panel. ``resets``: frames
    at which the physical motion was put back on the reference (their labels say so).
    """
    from tqdm import tqdm

    t0 = time.perf_counter()
    frames, n, (w, h) = render_frames(
        character, reference, physical, video_frames=video_frames, camera=camera, fps=fps,
        video_fps=video_fps, terrain=terrain, width=width, height=height, view=view,
        overlay_alpha=overlay_alpha, shadows=shadows, antialias=antialias, labels=labels,
        max_frames=max_frames, resets=resets,
    )  # fmt: skip
    rate = float(reference.fps if fps is None else fps)
    with tqdm(total=n, desc="render", unit="frame", disable=not progress, leave=False) as bar:

        def counted() -> Iterator[np.ndarray]:
            for f in frames:
                yield f
                bar.update(1)

        count = write_mp4(out_path, counted(), rate)
    return RenderResult(Path(out_path), count, w, h, rate, time.perf_counter() - t0)


__all__ = [
    "GHOST_ALPHA",
    "PHYSICAL_RGBA",
    "REFERENCE_RGBA",
    "RenderResult",
    "VideoInfo",
    "ViewOptions",
    "ensure_gl",
    "motion_qpos",
    "read_video",
    "render_frames",
    "render_side_by_side",
    "smooth_track",
    "video_info",
    "write_mp4",
]
