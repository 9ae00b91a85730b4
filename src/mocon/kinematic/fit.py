"""Reference motion from 2D keypoints: the 4-stage kinematic fit (paper eqs. 1-4).

Variables, for ``T`` frames: body pose ``theta_t`` (23 axis-angles, SMPL joints 1..23), global
rotation ``R_t`` (rotation vector), translation ``tau_t`` and one shape ``beta`` for the sequence.
The loss of a stage with weights ``w`` (``config/fit.yaml``, the supplement's table) is

    L = w_data  sum_t sum_k c_tk rho_s(a_t ||Pi(K_tk) - p_tk||)                        (eq. 2)
      + w_shape ||beta||^2 + w_pose sum_t ||theta_t||^2                                (eq. 3)
      + w_smooth sum_t (||D2 theta_t||^2 + ||D2 R_t||_F^2 + ||a D2 tau_t||^2)             (eq. 3)
      + w_scene sum_t sum_f rho_GM(SDF(x_tf))                                          (eq. 4)
      + w_pen sum_t sum_p max(0, -SDF(y_tp))^2                                         (ours)
      + w_skate sum_t sum_f c_tf ||(x_{t+1,f} - x_tf)_xy||^2                           (ours)
      + w_support sum_t max(0, min_{|s-t| <= W} min_f SDF(x_sf))^2                       (ours)
      + w_plant sum_f [sum_{t,t+1 in P_f} ||a_{t+1,f} - a_tf||^2 + sum_{t in P_f} SDF(x_tf)^2]   (ours)

with ``K_tk`` the body model's COCO-17 keypoints, ``Pi`` the camera projection, ``p_tk`` and ``c_tk``
the observed pixels and confidences, ``rho_s(r) = s^2 r^2 / (s^2 + r^2)`` SMPLify's robustifier
(``s = gmof_sigma_px``; ~``r^2`` for small residuals), ``a_t = max(1, image_scale / s_t)`` (ours) with
``s_t`` the frame's image scale at the person (px/m, ``f / depth`` of the current pelvis estimate, held
constant in the gradient; :meth:`Camera.pixels_per_metre`): a person smaller in the image than the
scale the weights were set at is held to the keypoints as if seen at that scale, where in raw pixels
(the paper's; ``image_scale`` 0: ``a_t = 1``) a distant person's keypoints lose weight against the
other terms with the square of the distance, ``D2 x_t = x_{t+1} - 2 x_t + x_{t-1}``, the
rotation's second difference taken on its matrix (no wrap-around), ``a = trans_scale`` and
``rho_GM`` Geman-McClure on the signed distance of the sole points ``x_tf`` (:func:`foot_points`;
per foot the lower of heel and toe, and with ``lowest_foot_only`` per frame only the lower foot, so a
swing foot is free). The penetration term (ours, not the paper's) is a one-sided squared hinge on the
scene SDF at the points ``y_tp`` of :func:`penetration_points` (the 24 joints, the 4 sole points and
the 8 bottom corners of the foot boxes of every frame: with the sole points alone the demo's fitted
stance foot stood on its centre pitched ~18 deg heel-down, its heel 3.5 cm under the floor, and the
tracker lifted the whole reference 37 mm on average to stand the character's feet on the ground): zero
above the surface and, unlike the robust contact term, growing with the depth, so that the deepest
violations are pushed out hardest; it is on in every stage with a ``penetration``
weight, since each stage moves the body (the depth of a monocular view trades against its height).
The skating term (ours, a contact-velocity term as in HuMoR or PhysCap, without a contact detector) holds
a sole point that is on the scene still: ``c_tf = max(0, 1 - max(h_tf, h_t+1,f) / contact_height)``
with ``h = max(0, SDF(x))`` the point's height above the surface at both frames, taken from the current
estimate and held constant in the gradient (a foot is not lifted to escape it), times the point's
horizontal step between the frames. Without it the fitted stance foot jitters with the monocular depth
of the body (4-10 cm per frame along the camera axis on the demo walk) and a tracker cannot follow it.
The support term (ours, :func:`support_term`; no stage weighs it in the shipped ``fit.yaml``, where the
measurements are: it grounds a far fit, but no physical result gained) asks the body's lowest sole point
to touch the surface at least once in every window of ``support_window`` seconds (``2 W + 1`` frames):
not robust, so a body floating far above the ground is pulled hardest, where the contact term's
Geman-McClure lets go of a foot a few ``sigma`` up; a flight shorter than the window (a run's, most of a
jump's) is free. A distant person's monocular depth trades their height above the ground against their
size: with the contact term alone the fit of a walk 21 m from a street camera stood ~1 m nearer along
the rays at the right size, its feet 0.3-0.5 m up, and gliding where its legs did not step.
The plant term (ours, :func:`plant_term`, a contact constraint as in HuMoR or PhysCap with the contacts
seen in the image; on only for a person smaller in the image than ``plant_max_scale`` px/m at the
initial pelvis, where the measurements in ``fit.yaml`` showed a gain) holds each foot ``f``
in the frames ``P_f`` in which :func:`mocon.kinematic.stance.planted_feet` sees its ankle keypoint
stand still: its ankle joint ``a`` does not move and its lower sole point ``x`` lies on the surface,
neither term gated by the current height (the skating term's weight fades as a foot rises, so a foot
could hover out of it). The ray through a still keypoint meets the ground in one point, so a planted
foot fixes the monocular depth of the body.
With the latent motion prior (:mod:`mocon.kinematic.motion_prior`, the default)
the pose variable is the per-frame latent ``z_t`` instead, ``theta = dec(z)``, and ``theta`` in the
pose-prior and smoothness terms is replaced by ``z`` (the paper's eq. 3; the stage weight times
``latent_prior_scale``); ``z`` starts as the encoding of the initial poses. ``motion_prior: none``
keeps the pose-space prior ``||theta_t||^2`` (weight times ``pose_prior_scale``). In a stage with a
``residual`` weight (stage 4) the latent fit also frees a per-frame rotation residual ``delta_t`` of the
leg joints (``residual_joints``), ``theta = dec(z) (+) delta`` (rotations composed), with
``w_residual ||delta||^2`` and ``delta``'s second difference in the smoothness term: the decoder couples
the legs (and frames), so without it the interaction term could lower the stance foot only through
``z``, which dragged the swing foot down with it (stairs: e_fz up from 18.7 to 25.2 mm). Each stage runs
L-BFGS (strong Wolfe line search) on all variables; the interaction term is on in stage 4 only.
A ``floor`` stage (the last, ours) then frees only a per-frame turn ``u_t`` of each foot about its ankle,
``theta_ankle = theta_ankle (+) u``, and the translation ``tau_t``, under the same loss with a far
larger penetration weight, ``w_turn ||u||^2`` and ``u``'s second difference in the smoothness term:
the pose the keypoints saw is kept while a foot that ends below the surface is turned (its pitch is
not in COCO-17) or the body raised out of it, the squared hinge with the stage-4 weight leaving the
heavily weighted data term free to push a foot corner 3-5 cm under the floor. The
scene SDF is built before the first stage that uses the scene, over the sole points grown by
``sdf_margin``, and rebuilt before a later one if a sole point has left its box.

Initialisation (:func:`initialise`): the standing pose (arms lowered by ``arm_down``), upright
(canonical +Y along world +Z), the pelvis on the camera ray through the observed hip midpoint at the
depth ``f L / l`` (``f`` the focal length, ``L`` the body's rest torso length, ``l`` the observed
shoulder-to-hip length in pixels, median-filtered over time), the heading chosen per frame among
``yaw_candidates`` by the reprojection error of the torso and face keypoints (a Viterbi pass keeps it
from flipping between frames), then a short rigid fit of rotation and translation on those keypoints.
Frames without confident torso keypoints take the depth and pelvis of their nearest neighbours.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
import roma
import torch
import trimesh
from scipy.ndimage import median_filter
from tqdm.auto import tqdm

from mocon import config as mconfig
from mocon.body.model import BodyModel, BodyOutput
from mocon.body.skeleton import ANKLES, NUM_JOINTS, NUM_KEYPOINTS
from mocon.errors import MoconError
from mocon.kinematic.camera import Camera
from mocon.kinematic.motion_prior import MotionVAE, load_prior
from mocon.kinematic.sdf import SceneSDF, geman_mcclure
from mocon.kinematic.stance import fill_nearest, planted_feet
from mocon.motion import Motion

# Keypoints used by the initialisation (COCO-17): face (0-4), shoulders (5, 6), hips (11, 12).
INIT_KEYPOINTS: tuple[int, ...] = (0, 1, 2, 3, 4, 5, 6, 11, 12)
L_SHOULDER, R_SHOULDER, L_HIP, R_HIP = 5, 6, 11, 12
# Sole points: under the ankle (heel side) and the foot (toe side) joints, left and right.
SOLE_JOINTS: tuple[int, ...] = (7, 8, 10, 11)
ARM_JOINTS = (16, 17)  # left, right shoulder


@dataclass
class Stage:
    name: str
    data: float
    pose_prior: float
    shape_prior: float
    smooth: float
    interaction: float
    iterations: int
    residual: float = 0.0  # weight of ||delta||^2 of the per-frame pose residual (latent prior only)
    penetration: float = 0.0  # weight of the one-sided squared hinge below the scene surface
    skate: float = 0.0  # weight of the horizontal steps of sole points on the scene surface
    support: float = 0.0  # weight of the squared height of the body's lowest sole point over a window
    plant: float = 0.0  # weight of the steps and heights of the feet seen planted (mocon.kinematic.stance)
    floor: bool = False  # only the feet's per-frame turns and the root translation are free
    foot_turn: float = 0.0  # weight of ||turn||^2 of the feet's per-frame turns (floor stage)

    SCENE_TERMS = ("interaction", "penetration", "skate", "support", "plant")

    @property
    def uses_scene(self) -> bool:
        """Whether a term of this stage needs the scene SDF."""
        return any(getattr(self, name) > 0 for name in self.SCENE_TERMS)


def _is_number(value: Any) -> bool:
    """An int or float config value (YAML's booleans and text like 1.0e7 are not)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


@dataclass
class FitConfig:
    """All tuning of the fit; :meth:`default` reads ``config/fit.yaml``."""

    stages: list[Stage]
    history_size: int = 20
    chunk: int = 5
    dtype: str = "float64"
    gmof_sigma_px: float = 100.0
    image_scale: float = 0.0  # px/m at the person at which the data term's pixels count (0: raw pixels)
    min_confidence: float = 0.05
    min_seen_keypoints: int = 6  # `mocon capture`: a frame with fewer confident keypoints is unseen
    max_unseen_gap: float = 1.0  # s: `mocon capture` fits across gaps of at most this many unseen frames
    trans_scale: float = 10.0
    pose_prior_scale: float = 1.0
    shape_prior_scale: float = 1.0
    motion_prior: str = "default"
    latent_prior_scale: float = 1.0
    residual_joints: Sequence[int] = (1, 2, 4, 5, 7, 8, 10, 11)
    sigma: float = 0.05
    interaction_scale: float = 1.0
    lowest_point_per_foot: bool = True
    lowest_foot_only: bool = False
    contact_height: float = 0.03  # m: a sole point this high above the surface has no skating weight
    support_window: float = 0.4  # s: the support term's window (the longest flight it leaves free)
    plant_speed: float = 1.0  # torso lengths per s: an ankle keypoint slower than this is planted
    plant_window: float = 0.33  # s: the ankle keypoint's image speed is taken over this span
    plant_min_duration: float = 0.1  # s: shorter runs of still frames are not a plant
    plant_max_scale: float = math.inf  # px/m: the plant term acts on a person smaller than this in the image
    sdf_resolution: int = 256
    sdf_margin: float = 0.6
    ankle_sole_offset: Sequence[float] = (0.0, -0.07, -0.02)
    foot_sole_offset: Sequence[float] = (0.0, -0.03, 0.03)
    arm_down: float = 1.2
    yaw_candidates: int = 8
    depth_median_window: int = 9
    rigid_iterations: int = 20
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        scale = self.image_scale
        if not (_is_number(scale) and math.isfinite(scale) and scale >= 0):
            raise MoconError(
                f"fit config: data.image_scale must be a number >= 0 (px per metre at the person; 0: raw "
                f"pixels), got {scale!r}"
            )

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FitConfig:
        flat: dict[str, Any] = {}
        for section in ("optimizer", "data", "prior", "interaction", "init"):
            flat.update(data.get(section) or {})
        names = {f.name for f in fields(cls)}
        unknown = set(flat) - names
        if unknown:
            raise MoconError(f"fit config: unknown option(s) {sorted(unknown)}")
        try:
            stages = [Stage(**s) for s in data["stages"]]
        except (KeyError, TypeError) as exc:
            raise MoconError(f"fit config: bad 'stages' ({exc})") from None
        for stage in stages:
            for f in fields(Stage):
                value = getattr(stage, f.name)
                if f.type in ("float", float) and not _is_number(value):
                    raise MoconError(
                        f"fit config: stage {stage.name!r} {f.name} must be a number, got {value!r}"
                        " (YAML reads 1.0e7 as text: write 1.0e+7)"
                    )
        return cls(stages=stages, **flat)

    @classmethod
    def default(cls, iterations_scale: float = 1.0, **overrides: Any) -> FitConfig:
        """The shipped configuration; ``iterations_scale`` shortens or lengthens every stage."""
        cfg = cls.from_dict(mconfig.load("fit"))
        for s in cfg.stages:
            s.iterations = max(1, int(round(s.iterations * iterations_scale)))
        unknown = sorted(set(overrides) - {f.name for f in fields(cls)})
        if unknown:
            raise MoconError(f"fit config: unknown option {unknown[0]!r}")
        return replace(cfg, **overrides)  # checked as the file's values are

    @property
    def torch_dtype(self) -> torch.dtype:
        return torch.float64 if self.dtype == "float64" else torch.float32


@dataclass
class FitResult:
    motion: Motion  # the fitted reference motion
    init: Motion  # the initialisation the fit started from
    history: list[dict[str, float]]  # per stage: the loss terms at its end
    sdf: SceneSDF | None = None


# ------------------------------------------------------------------------------------------ checks
def check_keypoints(keypoints: Any, num_frames: int | None = None, source: str = "keypoints") -> np.ndarray:
    """(T, 17, 3) float array of x, y, confidence from an array or a keypoint track; MoconError if bad."""
    arr = getattr(keypoints, "keypoints", keypoints)
    arr = np.asarray(arr, dtype=np.float64)
    if arr.ndim != 3 or arr.shape[1:] != (NUM_KEYPOINTS, 3):
        raise MoconError(
            f"{source}: keypoints must be (T, {NUM_KEYPOINTS}, 3) x, y, confidence, got {arr.shape}"
        )
    if arr.shape[0] == 0:
        raise MoconError(f"{source}: no frames")
    if num_frames is not None and arr.shape[0] != num_frames:
        raise MoconError(f"{source}: keypoints for {arr.shape[0]} frames, expected {num_frames}")
    bad = ~np.isfinite(arr).reshape(arr.shape[0], -1).all(axis=1)
    if bad.any():
        raise MoconError(f"{source}: keypoints are not finite at frame {int(np.argmax(bad))}")
    conf = arr[..., 2]
    if (conf < 0).any():
        raise MoconError(f"{source}: negative confidence at frame {int(np.argmax((conf < 0).any(axis=1)))}")
    if not (conf > 0).any():
        raise MoconError(f"{source}: all keypoint confidences are zero: nothing to fit")
    return arr


# ---------------------------------------------------------------------------------------- geometry
def _upright_rotation(yaw: np.ndarray) -> np.ndarray:
    """(N,) heading angles -> (N, 3, 3) root rotations: canonical +Y -> world +Z, +Z (facing) -> heading."""
    f = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=-1)
    up = np.broadcast_to(np.array([0.0, 0.0, 1.0]), f.shape)
    left = np.cross(up, f)
    return np.stack([left, up, f], axis=-1)  # columns: images of canonical X, Y, Z


def _standing_pose(num_frames: int, arm_down: float) -> np.ndarray:
    poses = np.zeros((num_frames, NUM_JOINTS, 3))
    poses[:, ARM_JOINTS[0], 2] = -arm_down  # left arm (+X) rotated down about +Z
    poses[:, ARM_JOINTS[1], 2] = arm_down
    return poses


LinkBoxes = tuple[torch.Tensor, torch.Tensor]  # (24, 3) centres, (24, 3) half extents


def _link_boxes(body: BodyModel, shape: torch.Tensor, dtype: torch.dtype) -> LinkBoxes | None:
    """(24, 3) centres and half extents of the body model's link boxes, each in its joint's frame; None
    for a body model without link boxes."""
    try:
        boxes = body.link_boxes(shape.detach())
    except NotImplementedError:
        return None
    return torch.as_tensor(boxes.center, dtype=dtype), torch.as_tensor(boxes.half_extents, dtype=dtype)


def _in_joint_frames(out: BodyOutput, joints: tuple[int, ...], off: torch.Tensor) -> torch.Tensor:
    """(T, J, K, 3) the points at offsets ``off`` (J, K, 3) in the frames of ``joints``."""
    idx = list(joints)
    return out.joints[:, idx, None] + torch.einsum("tjab,jkb->tjka", out.rotations[:, idx], off)


def _sole_points(out: BodyOutput, boxes: LinkBoxes | None, cfg: FitConfig) -> torch.Tensor:
    """:func:`foot_points` from the link boxes ``boxes`` (:func:`_link_boxes`)."""
    dtype = out.joints.dtype
    if boxes is None:
        a = torch.as_tensor(cfg.ankle_sole_offset, dtype=dtype)
        f = torch.as_tensor(cfg.foot_sole_offset, dtype=dtype)
        off = torch.stack([a, a, f, f])
    else:
        center, half = boxes
        off = center[list(SOLE_JOINTS)].clone()
        off[:, 1] -= half[list(SOLE_JOINTS), 1]
    return _in_joint_frames(out, SOLE_JOINTS, off[:, None])[:, :, 0]


def _box_corners(out: BodyOutput, boxes: LinkBoxes | None) -> torch.Tensor:
    """:func:`sole_corners` from the link boxes ``boxes`` (:func:`_link_boxes`)."""
    t = out.joints.shape[0]
    if boxes is None:
        return out.joints.new_zeros((t, 0, 3))
    center, half = (b[list(ANKLES)] for b in boxes)  # (2, 3)
    signs = torch.tensor([[sx, -1.0, sz] for sx in (-1.0, 1.0) for sz in (-1.0, 1.0)], dtype=center.dtype)
    return _in_joint_frames(out, ANKLES, center[:, None] + signs[None] * half[:, None]).reshape(t, 8, 3)


def foot_points(body: BodyModel, out: BodyOutput, shape: torch.Tensor, cfg: FitConfig) -> torch.Tensor:
    """(T, 4, 3) sole points: left/right ankle (heel side), left/right foot (toe side).

    Each is its joint plus a fixed offset in that joint's frame: the bottom centre of the joint's link
    box when the body model gives link boxes (``center - (0, half_y, 0)``), else the configured
    ``ankle_sole_offset`` / ``foot_sole_offset`` (canonical axes: +Y up, +Z forward).
    """
    return _sole_points(out, _link_boxes(body, shape, out.joints.dtype), cfg)


def sole_corners(body: BodyModel, out: BodyOutput, shape: torch.Tensor) -> torch.Tensor:
    """(T, 8, 3) the 4 bottom corners of each foot's box, left foot first: the ankles' link boxes (on
    FreeBody the foot from heel to toe tips), ``center + (+-half_x, -half_y, +-half_z)`` in the ankle's
    frame; (T, 0, 3) for a body model without link boxes."""
    return _box_corners(out, _link_boxes(body, shape, out.joints.dtype))


def penetration_points(body: BodyModel, out: BodyOutput, shape: torch.Tensor, cfg: FitConfig) -> torch.Tensor:
    """(T, 36, 3) points that must stay above the scene: the 24 joints, the 4 sole points
    (:func:`foot_points`), then the 8 bottom corners of the foot boxes (:func:`sole_corners`; none
    without link boxes). The link boxes are looked up once for both."""
    boxes = _link_boxes(body, shape, out.joints.dtype)
    return torch.cat([out.joints, _sole_points(out, boxes, cfg), _box_corners(out, boxes)], dim=1)


def support_term(lowest: torch.Tensor, half: int) -> torch.Tensor:
    """sum_t max(0, min_{|s - t| <= half} h_s)^2 with ``h_s`` (``lowest``, (T,)) the height of frame
    s's lowest sole point above the scene: a body that does not touch the surface anywhere in a window
    of ``2 half + 1`` frames is pulled down, not robustly, however far it floats (a distant person's
    monocular depth trades its height against its size, and the robust contact term lets go of a foot
    more than a few ``sigma`` up), while a flight shorter than the window (a jump, a run) is free."""
    if half > 0:
        padded = torch.cat([lowest[:1].expand(half), lowest, lowest[-1:].expand(half)])
        lowest = padded.unfold(0, 2 * half + 1, 1).min(dim=1).values
    return (torch.relu(lowest) ** 2).sum()


def plant_term(ankles: torch.Tensor, heights: torch.Tensor, planted: torch.Tensor) -> torch.Tensor:
    """sum_f [ sum_{t, t+1 planted} ||a_{t+1,f} - a_tf||^2 + sum_{t planted} h_tf^2 ]: each foot seen
    planted in the image (``planted``, (T, 2) bool, :func:`mocon.kinematic.stance.planted_feet`) holds its
    ankle joint ``a`` (``ankles``, (T, 2, 3)) still and its lower sole point on the surface (``heights``,
    (T, 2), signed distance; two-sided, not robust): neither gated by the current height, so a foot cannot
    hover to escape it (the skate term's weight fades above ``contact_height``)."""
    pair = (planted[1:] & planted[:-1]).to(ankles.dtype)
    step = ((ankles[1:] - ankles[:-1]) ** 2).sum(-1)
    return (pair * step).sum() + (planted.to(heights.dtype) * heights**2).sum()


def _gmof(r2: torch.Tensor, sigma: float) -> torch.Tensor:
    s2 = sigma * sigma
    return s2 * r2 / (s2 + r2)


# ------------------------------------------------------------------------------------ initialisation
def initialise(
    kp: np.ndarray, camera: Camera, body: BodyModel, cfg: FitConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Standing, upright initial motion (see module docstring): poses (T,24,3), trans (T,3), shape."""
    T = kp.shape[0]
    dtype = cfg.torch_dtype
    shape = body.zero_shape().to(dtype)
    conf = np.where(kp[..., 2] >= cfg.min_confidence, kp[..., 2], 0.0)
    # Rest torso length of the body (COCO shoulder midpoint to hip midpoint, standing pose).
    stand = _standing_pose(1, cfg.arm_down)
    with torch.no_grad():
        rest = body(torch.as_tensor(stand, dtype=dtype), torch.zeros(1, 3, dtype=dtype), shape)
    rk = rest.keypoints[0].numpy()
    torso3d = 0.5 * (np.linalg.norm(rk[L_SHOULDER] - rk[L_HIP]) + np.linalg.norm(rk[R_SHOULDER] - rk[R_HIP]))
    pelvis_rest = rest.joints[0, 0].numpy()
    hip_mid_rest = 0.5 * (rk[L_HIP] + rk[R_HIP])

    ok_l = (conf[:, L_SHOULDER] > 0) & (conf[:, L_HIP] > 0)
    ok_r = (conf[:, R_SHOULDER] > 0) & (conf[:, R_HIP] > 0)
    len_l = np.linalg.norm(kp[:, L_SHOULDER, :2] - kp[:, L_HIP, :2], axis=-1)
    len_r = np.linalg.norm(kp[:, R_SHOULDER, :2] - kp[:, R_HIP, :2], axis=-1)
    torso_px = np.where(ok_l & ok_r, np.maximum(len_l, len_r), np.where(ok_l, len_l, len_r))
    valid = (ok_l | ok_r) & (torso_px > 1.0)
    if not valid.any():
        raise MoconError("keypoints: no frame has a confident shoulder and hip on the same side")
    depth = np.where(valid, camera.focal * torso3d / np.maximum(torso_px, 1e-6), 0.0)
    depth = fill_nearest(depth, valid)
    w = min(cfg.depth_median_window, T if T % 2 else T - 1)
    if w > 1:
        depth = median_filter(depth, size=w, mode="nearest")

    # Hip midpoint pixel (either hip if only one is seen), back-projected at that depth.
    hip_ok = (conf[:, L_HIP] > 0) | (conf[:, R_HIP] > 0)
    wl, wr = (conf[:, L_HIP] > 0).astype(float), (conf[:, R_HIP] > 0).astype(float)
    denom = np.maximum(wl + wr, 1e-9)[:, None]
    hip_px = (wl[:, None] * kp[:, L_HIP, :2] + wr[:, None] * kp[:, R_HIP, :2]) / denom
    if not hip_ok.any():
        raise MoconError("keypoints: no frame has a confident hip")
    hip_px = fill_nearest(hip_px, hip_ok)
    hip_world = camera.back_project(hip_px, depth)
    trans = hip_world - hip_mid_rest  # standing upright: the hip midpoint sits at pelvis + (hip_mid - pelvis)
    del pelvis_rest

    # Heading: the best of K candidates per frame, smoothed by a Viterbi pass.
    K = max(1, cfg.yaw_candidates)
    yaws = 2 * math.pi * np.arange(K) / K
    rots = _upright_rotation(yaws)  # (K, 3, 3)
    cand_root = np.repeat(roma.rotmat_to_rotvec(torch.as_tensor(rots)).numpy()[:, None], T, axis=1)
    poses = np.repeat(_standing_pose(T, cfg.arm_down)[None], K, axis=0)  # (K, T, 24, 3)
    poses[:, :, 0] = cand_root
    sel = list(INIT_KEYPOINTS)
    with torch.no_grad():
        out = body(
            torch.as_tensor(poses.reshape(K * T, NUM_JOINTS, 3), dtype=dtype),
            torch.as_tensor(np.tile(trans, (K, 1)), dtype=dtype),
            shape,
        )
        # Rotations about the root move the hips: re-centre each candidate's hip midpoint on the ray.
        kpts = out.keypoints.numpy().reshape(K, T, NUM_KEYPOINTS, 3)
    shift = hip_world[None] - 0.5 * (kpts[:, :, L_HIP] + kpts[:, :, R_HIP])
    kpts = kpts + shift[:, :, None]
    pix = camera.project(kpts[:, :, sel])
    err = (conf[None, :, sel] * np.linalg.norm(pix - kp[None, :, sel, :2], axis=-1) ** 2).sum(-1)  # (K, T)
    choice = _viterbi(err, yaws)
    root = cand_root[choice, np.arange(T)]
    trans = trans + shift[choice, np.arange(T)]

    poses0 = _standing_pose(T, cfg.arm_down)
    poses0[:, 0] = root
    if cfg.rigid_iterations > 0:
        poses0[:, 0], trans = _rigid_fit(kp, conf, camera, body, poses0, trans, shape, cfg)
    return poses0, trans, shape.numpy()


def _viterbi(err: np.ndarray, yaws: np.ndarray) -> np.ndarray:
    """Per-frame candidate index minimising sum err + a penalty on heading changes between frames."""
    K, T = err.shape
    d = np.abs(yaws[:, None] - yaws[None, :])
    d = np.minimum(d, 2 * math.pi - d)
    scale = float(np.median(err.min(axis=0))) + 1.0
    trans_cost = scale * (d / (math.pi / 4)) ** 2
    cost = err[:, 0].copy()
    back = np.zeros((T, K), dtype=int)
    for t in range(1, T):
        total = cost[:, None] + trans_cost  # from i to j
        back[t] = np.argmin(total, axis=0)
        cost = total[back[t], np.arange(K)] + err[:, t]
    path = np.empty(T, dtype=int)
    path[-1] = int(np.argmin(cost))
    for t in range(T - 1, 0, -1):
        path[t - 1] = back[t, path[t]]
    return path


def _rigid_fit(
    kp: np.ndarray,
    conf: np.ndarray,
    camera: Camera,
    body: BodyModel,
    poses: np.ndarray,
    trans: np.ndarray,
    shape: torch.Tensor,
    cfg: FitConfig,
) -> tuple[np.ndarray, np.ndarray]:
    dtype = cfg.torch_dtype
    sel = list(INIT_KEYPOINTS)
    fixed = torch.as_tensor(poses[:, 1:], dtype=dtype)
    root = torch.as_tensor(poses[:, 0], dtype=dtype).clone().requires_grad_(True)
    tr = torch.as_tensor(trans, dtype=dtype).clone().requires_grad_(True)
    target = torch.as_tensor(kp[:, sel, :2], dtype=dtype)
    c = torch.as_tensor(conf[:, sel], dtype=dtype)
    opt = torch.optim.LBFGS([root, tr], lr=1.0, max_iter=cfg.rigid_iterations, line_search_fn="strong_wolfe")

    def closure() -> torch.Tensor:
        opt.zero_grad()
        out = body(torch.cat([root[:, None], fixed], dim=1), tr, shape)
        r2 = ((camera.project_torch(out.keypoints[:, sel]) - target) ** 2).sum(-1)
        loss = (c * _gmof(r2, cfg.gmof_sigma_px)).sum()
        loss.backward()
        return loss

    opt.step(closure)
    return root.detach().numpy(), tr.detach().numpy()


# -------------------------------------------------------------------------------------------- fit
def scene_sdf_for(scene: trimesh.Trimesh | SceneSDF, feet: np.ndarray, cfg: FitConfig) -> SceneSDF:
    """The scene's SDF on a grid over the feet's bounding box grown by ``sdf_margin``."""
    if isinstance(scene, SceneSDF):
        return scene
    pts = feet.reshape(-1, 3)
    bounds = np.stack([pts.min(0) - cfg.sdf_margin, pts.max(0) + cfg.sdf_margin])
    return SceneSDF.from_scene(scene, bounds, resolution=cfg.sdf_resolution)


def _inside(sdf: SceneSDF, points: np.ndarray) -> bool:
    """Whether all ``points`` (..., 3) lie in the SDF's grid box (where its distances are exact)."""
    pts = points.reshape(-1, 3)
    return bool(((pts >= sdf.lo) & (pts <= sdf.hi)).all())


def resolve_motion_prior(spec: MotionVAE | str | os.PathLike[str] | None) -> MotionVAE | None:
    """``"default"``: the shipped weights; ``"none"`` / ``None``: no motion prior; else a weights path."""
    if spec is None or isinstance(spec, MotionVAE):
        return spec
    text = str(spec)
    if text.lower() == "none":
        return None
    return load_prior(None if text.lower() == "default" else text, dtype=torch.float64)


class _Problem:
    """The variables and the loss of eq. 1 for one sequence.

    Without a motion prior the body pose variable is ``theta`` itself (pose prior ``||theta||^2``);
    with one it is the per-frame latent ``z`` (initialised by encoding the initial poses), the pose is
    its decoding and the prior and smoothness terms act on ``z`` (eq. 3).
    """

    def __init__(
        self, kp, conf, camera, body, poses0, trans0, shape0, cfg: FitConfig, prior: MotionVAE | None = None,
        fps: float = 30.0,
    ) -> None:
        dt = cfg.torch_dtype
        self.cfg, self.camera, self.body, self.prior = cfg, camera, body, prior
        self.support_half = max(0, int(round(cfg.support_window * fps / 2)))  # window half-width, frames
        planted = planted_feet(kp, fps, cfg.plant_speed, cfg.plant_window, cfg.plant_min_duration,
                               cfg.min_confidence)  # fmt: skip
        self.planted = torch.as_tensor(planted)
        self.target = torch.as_tensor(kp[..., :2], dtype=dt)
        self.conf = torch.as_tensor(conf, dtype=dt)
        self.root = torch.as_tensor(poses0[:, 0], dtype=dt).clone().requires_grad_(True)
        theta0 = torch.as_tensor(poses0[:, 1:], dtype=dt)
        if prior is None:
            self.pose_var = theta0.clone().requires_grad_(True)
        else:
            self.prior = prior.to(dt)
            with torch.no_grad():
                z0 = self.prior.encode_poses(theta0)
            self.pose_var = z0.clone().requires_grad_(True)
        self.trans = torch.as_tensor(trans0, dtype=dt).clone().requires_grad_(True)
        self.shape = torch.as_tensor(shape0, dtype=dt).clone().requires_grad_(True)
        # Per-frame rotation residual of the residual joints on top of the decoded pose (latent prior
        # only; a variable in the stages with a residual weight, zero until the first of them).
        self.res_idx = [j - 1 for j in cfg.residual_joints]  # body-joint index (SMPL joint - 1)
        self.residual = torch.zeros(len(theta0), len(self.res_idx), 3, dtype=dt, requires_grad=True)
        # Per-frame turn of each foot about its ankle (the floor stage's variable; zero before it).
        self.turn_idx = [j - 1 for j in ANKLES]
        self.foot_turn = torch.zeros(len(theta0), len(ANKLES), 3, dtype=dt, requires_grad=True)
        self.sdf: SceneSDF | None = None

    def params_for(self, stage: Stage) -> list[torch.Tensor]:
        if stage.floor:
            return [self.foot_turn, self.trans]
        extra = [self.residual] if self.prior is not None and stage.residual > 0 else []
        return [self.root, self.pose_var, self.trans, self.shape, *extra]

    @property
    def params(self) -> list[torch.Tensor]:
        return [self.root, self.pose_var, self.trans, self.shape]

    @property
    def theta(self) -> torch.Tensor:
        """(T, 23, 3) body axis-angles: the pose variable, or the decoding of z composed with the residual;
        then the ankles composed with the feet's turns."""
        if self.prior is None:
            theta = self.pose_var
        else:
            theta = self.prior.decode_poses(self.pose_var)
            if self.res_idx:
                composed = roma.rotvec_composition([theta[:, self.res_idx], self.residual])
                theta = theta.index_copy(1, torch.as_tensor(self.res_idx), composed)
        turned = roma.rotvec_composition([theta[:, self.turn_idx], self.foot_turn])
        return theta.index_copy(1, torch.as_tensor(self.turn_idx), turned)

    def forward(self, theta: torch.Tensor | None = None) -> BodyOutput:
        theta = self.theta if theta is None else theta
        return self.body(torch.cat([self.root[:, None], theta], dim=1), self.trans, self.shape)

    def terms(self, stage: Stage) -> dict[str, torch.Tensor]:
        cfg = self.cfg
        out = self.forward()
        r2 = ((self.camera.project_torch(out.keypoints) - self.target) ** 2).sum(-1)
        if cfg.image_scale > 0:  # a person smaller in the image: residuals as pixels at image_scale
            scale = self.camera.pixels_per_metre(out.joints[:, 0].detach().numpy())
            a = np.maximum(1.0, cfg.image_scale / scale)
            r2 = r2 * torch.as_tensor(a**2, dtype=r2.dtype)[:, None]
        terms = {
            "data": (self.conf * _gmof(r2, cfg.gmof_sigma_px)).sum(),
            "pose_prior": (self.pose_var**2).sum(),  # ||theta||^2, or ||z||^2 with the motion prior
            "shape_prior": (self.shape**2).sum(),
        }
        smooth = torch.zeros((), dtype=r2.dtype)
        if self.pose_var.shape[0] >= 3:
            d2 = lambda x: x[2:] - 2 * x[1:-1] + x[:-2]  # noqa: E731
            rm = roma.rotvec_to_rotmat(self.root)
            smooth = (
                (d2(self.pose_var) ** 2).sum()
                + (d2(rm) ** 2).sum()
                + ((cfg.trans_scale * d2(self.trans)) ** 2).sum()
            )
            if self.prior is not None and stage.residual > 0:
                smooth = smooth + (d2(self.residual) ** 2).sum()
            if stage.floor:
                smooth = smooth + (d2(self.foot_turn) ** 2).sum()
        terms["smooth"] = smooth
        if self.prior is not None and stage.residual > 0:
            terms["residual"] = (self.residual**2).sum()
        if stage.floor:
            terms["foot_turn"] = (self.foot_turn**2).sum()
        if self.sdf is not None and stage.uses_scene:
            points = penetration_points(self.body, out, self.shape, cfg)  # joints, soles, box corners
            dist = self.sdf.sample(points)  # (T, 36)
            soles = slice(NUM_JOINTS, NUM_JOINTS + 4)
            sole, d = points[:, soles], dist[:, soles]  # the 4 sole points (foot_points) and their SDF
            if stage.penetration > 0:
                terms["penetration"] = (torch.relu(-dist) ** 2).sum()
            if stage.interaction > 0:
                di = d
                if cfg.lowest_point_per_foot:  # each foot's contact: the lower of its heel and toe points
                    di = torch.minimum(di[:, :2], di[:, 2:])
                if cfg.lowest_foot_only:  # per frame only the lower foot: the swing foot is left free
                    di = di.min(dim=1).values
                terms["interaction"] = geman_mcclure(di, cfg.sigma).sum()
            if stage.skate > 0 and out.joints.shape[0] >= 2:
                h = d.detach().clamp(min=0.0)  # held constant in the gradient
                c = (1.0 - torch.maximum(h[1:], h[:-1]) / cfg.contact_height).clamp(min=0.0)
                terms["skate"] = (c * ((sole[1:, :, :2] - sole[:-1, :, :2]) ** 2).sum(-1)).sum()
            if stage.support > 0:
                terms["support"] = support_term(d.min(dim=1).values, self.support_half)
            if stage.plant > 0 and out.joints.shape[0] >= 2:
                terms["plant"] = plant_term(out.joints[:, list(ANKLES)], torch.minimum(d[:, :2], d[:, 2:]),
                                            self.planted)  # fmt: skip
        return terms

    def loss(self, stage: Stage) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        terms = self.terms(stage)
        weights = {
            "data": stage.data,
            "pose_prior": stage.pose_prior
            * (self.cfg.pose_prior_scale if self.prior is None else self.cfg.latent_prior_scale),
            "shape_prior": stage.shape_prior * self.cfg.shape_prior_scale,
            "smooth": stage.smooth,
            "interaction": stage.interaction * self.cfg.interaction_scale,
            "residual": stage.residual,
            "penetration": stage.penetration,
            "skate": stage.skate,
            "support": stage.support,
            "plant": stage.plant,
            "foot_turn": stage.foot_turn,
        }
        total = sum(weights[k] * v for k, v in terms.items())
        return total, terms  # type: ignore[return-value]

    def motion(self, fps: float, body_model: str, source: str) -> Motion:
        with torch.no_grad():
            poses = torch.cat([self.root[:, None], self.theta], dim=1).numpy()
        return Motion(
            poses=poses,
            trans=self.trans.detach().numpy(),
            shape=self.shape.detach().numpy(),
            fps=fps,
            body_model=body_model,
            source=source,
        )


def fit(
    keypoints: Any,
    camera: Camera,
    body: BodyModel,
    fps: float | None = None,
    scene: trimesh.Trimesh | SceneSDF | None = None,
    config: FitConfig | None = None,
    num_frames: int | None = None,
    progress: bool = True,
    interaction: bool = True,
    motion_prior: MotionVAE | str | None = "config",
) -> FitResult:
    """Fit a reference motion to COCO-17 keypoints (T, 17, 3) seen by ``camera``.

    ``keypoints``: an array or a keypoint track (anything with a ``keypoints`` array and maybe ``fps``).
    ``scene``: a mesh or SDF for the stage-4 interaction term (``None`` or ``interaction=False``: off).
    ``num_frames``: the number of frames the input claims; a mismatch is a :class:`MoconError`.
    ``motion_prior``: a :class:`MotionVAE`, a weights path, ``"default"`` (shipped weights), ``"none"``
    (pose-space prior) or ``"config"`` (the config's ``motion_prior``).
    """
    cfg = config or FitConfig.default()
    kp = check_keypoints(keypoints, num_frames)
    if fps is None:
        fps = float(getattr(keypoints, "fps", 30.0) or 30.0)
    if not (np.isfinite(fps) and fps > 0):
        raise MoconError(f"fps must be positive, got {fps}")
    conf = np.where(kp[..., 2] >= cfg.min_confidence, kp[..., 2], 0.0)
    source = str(getattr(keypoints, "source", "keypoints"))
    model_id = getattr(body, "model_id", "free")

    poses0, trans0, shape0 = initialise(kp, camera, body, cfg)
    init = Motion(poses=poses0, trans=trans0, shape=shape0, fps=fps, body_model=model_id, source=source)
    prior = resolve_motion_prior(cfg.motion_prior if motion_prior == "config" else motion_prior)
    prob = _Problem(kp, conf, camera, body, poses0, trans0, shape0, cfg, prior, fps=fps)
    history: list[dict[str, float]] = []
    stages = [s for s in cfg.stages if scene is not None or not s.floor]  # no scene: no floor to clear
    if float(np.median(camera.pixels_per_metre(trans0))) >= cfg.plant_max_scale:  # a person seen large
        stages = [replace(s, plant=0.0) for s in stages]
    total_iters = sum(s.iterations for s in stages)
    bar = tqdm(total=total_iters, desc="fit", unit="it", disable=not progress, leave=False)
    try:
        for stage in stages:
            stage = Stage(**{**stage.__dict__, "interaction": stage.interaction if interaction else 0.0})
            if scene is None:
                stage = replace(stage, **dict.fromkeys(Stage.SCENE_TERMS, 0.0))
            if stage.uses_scene:
                with torch.no_grad():
                    feet = foot_points(body, prob.forward(), prob.shape, cfg).numpy()
                if prob.sdf is None or not _inside(prob.sdf, feet):
                    bar.set_postfix_str("building scene SDF")
                    prob.sdf = scene_sdf_for(scene, feet, cfg)
            opt = torch.optim.LBFGS(
                prob.params_for(stage),
                lr=1.0,
                max_iter=cfg.chunk,
                history_size=cfg.history_size,
                line_search_fn="strong_wolfe",
                tolerance_grad=1e-9,
                tolerance_change=1e-12,
            )

            def closure(stage: Stage = stage, opt: torch.optim.Optimizer = opt) -> torch.Tensor:
                opt.zero_grad()
                total, _ = prob.loss(stage)
                total.backward()
                return total

            done = 0
            while done < stage.iterations:
                n = min(cfg.chunk, stage.iterations - done)
                opt.param_groups[0]["max_iter"] = n
                value = opt.step(closure)
                done += n
                bar.update(n)
                bar.set_postfix_str(f"{stage.name} loss={float(value.detach()):.4g}")
                if not torch.isfinite(value.detach()):
                    raise MoconError(f"fit diverged in {stage.name} (loss {float(value)})")
            with torch.no_grad():
                total, terms = prob.loss(stage)
            history.append({"total": float(total), **{k: float(v) for k, v in terms.items()}})
    finally:
        bar.close()
    return FitResult(motion=prob.motion(fps, model_id, source), init=init, history=history, sdf=prob.sdf)
