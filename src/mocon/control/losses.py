"""The sampling losses of Neural MoCon ("Motion capture with neural motion control"), vectorised.

Every function scores ``C`` simulated candidates against one reference frame at once: candidate arrays
are ``(C, ...)``, reference arrays the same without the leading axis (or with a leading axis of 1).
Terms (paper, Eqs. for L_tra, L_dyn, L_ban, L_reproj, L_sam):

    L_tra    = ||q_t - q~_t||^2 + ||j_t - j~_t||^2                                  (Eq. L_tra)
    L_dyn    = ||qdot_t - qdot~_t||^2 + ||jdot_t - jdot~_t||^2                      (Eq. L_dyn)
    L_ban    = sum_m ||d^m_t - d~^m_t||^2 + ||jdot^CoM_t - jdot~^CoM_t||^2,
               d^m = (j^m - j^CoM)|_{z=0}                                           (Eq. L_ban)
    L_reproj = sum_k sigma_k ||Pi(j_t)_k - p_{t,k}||^2 / s_t^2                       (Eq. L_reproj)
    L_root   = ||log(R_0^T R~_0)||^2, the root orientation alone                    (not in the paper)
    L_slide  = sum_{f planted} sum_{i in f} ||(j_i - j^0_i)|_xy||^2                  (not in the paper)
    L_mom    = ||h_t - h~_t||^2, h = L / M the centroidal angular momentum per kg   (not in the paper)
    L_sam    = w . (L_tra, L_dyn, L_ban, L_reproj, L_root, L_slide, L_mom)          (Eq. L_sam)

``q`` are the rotations of the root and the 17 movable joints (axis-angle); their difference is the
geodesic angle of ``R(q)^T R(q~)`` (equal to ``||q - q~||`` for small rotations, and free of the
axis-angle wrap at pi). ``j`` the 24 joint positions, dots their velocities, the end effectors ``m`` are
:data:`mocon.body.skeleton.END_EFFECTORS` (feet, hands, head). The paper sums the terms with unit weights;
we keep one weight per squared norm (``config/control.yaml``, ``weights``) so the units (rad^2, m^2,
(rad/s)^2, (m/s)^2, px^2) can be balanced. ``L_root`` is ours: the root orientation on its own (in
L_tra it is one rotation of 18; public SamCon weighs it apart, and the run's trunk tilted 20-40 deg
without it). L_tra's joint term is split at the root, ``||j - j~||^2 ~ sum_j ||(j_j - r) - (j~_j -
r~)||^2 + 24 ||r - r~||^2`` (cross terms aside), so that the pose and where the body is are weighed
apart (``tra_joints``, ``tra_root``): with the world term alone a character that lags the reference
by 5-10 cm (a slower gait, a weaker push-off) lowers the loss most by dragging its stance foot
forward, and a run or kick that falls behind is lost. ``L_slide`` is ours too: how far a foot that
the reference keeps planted (:func:`mocon.control.grounding.planted_feet`) slid over the frame,
``j^0`` the joints of the start state. L_reproj is divided by ``s_t^2``, ``s_t = f / z_t`` the image
scale at the person (pixels per metre at the reference root's depth ``z_t``): the keypoint error as a
length at the person, so that its weight does not depend on how large the person is in the image (the
paper's px^2 weighs a person 25 m from a street camera, 48 px/m, 48x less against the other terms than
one 4.4 m from the demo's, 333 px/m). ``L_mom`` is ours as well (``ban_ang_mom``): the body's spin about
its centre of mass (:class:`mocon.sim.rollout.Kinematics`), which no contact can change in flight, so
a take-off is judged by the rotation it starts and not only by the pose it reaches: the tracked jump
left the ground spinning forward, h_y = +0.12 m^2/s against the reference's -0.07..-0.18, and tumbled.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from mocon.body.skeleton import ANKLES, END_EFFECTORS, FEET, NUM_JOINTS, NUM_KEYPOINTS
from mocon.errors import MoconError
from mocon.kinematic.camera import Camera

NUM_ROT = 18  # root orientation + 17 movable joints
FOOT_JOINTS = tuple(zip(ANKLES, FEET, strict=True))  # (ankle, toes) of the left and right foot

TERMS: tuple[str, ...] = (
    "tra_pose",
    "tra_joints",
    "dyn_pose",
    "dyn_joints",
    "ban_ee",
    "ban_com_vel",
    "reproj",
    "root_rot",
    "tra_root",
    "foot_slide",
    "ban_ang_mom",
)


@dataclass
class Features:
    """What the losses compare, for ``C`` candidates (leading axis) or one reference frame.

    rot: (C, 18, 3) axis-angle of the root orientation and the 17 movable joints (MOVABLE_SMPL order).
    ang_vel: (C, 18, 3) their angular velocities (rad/s), in the same convention for sim and reference.
    joints: (C, 24, 3) world joint positions; joint_vel (C, 24, 3) their linear velocities.
    com: (C, 3) centre of mass; com_vel: (C, 3) its velocity.
    ang_mom: (C, 3) centroidal angular momentum per unit mass (m^2/s).
    keypoints: (C, 17, 3) COCO-17 world keypoints, only needed for L_reproj.
    """

    rot: np.ndarray
    ang_vel: np.ndarray
    joints: np.ndarray
    joint_vel: np.ndarray
    com: np.ndarray
    com_vel: np.ndarray
    ang_mom: np.ndarray
    keypoints: np.ndarray | None = None

    def __getitem__(self, idx: object) -> Features:
        """Candidates ``idx`` (an index array, slice or int-with-axis kept via ``[i:i+1]``)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        return Features(**{k: (None if v is None else v[idx]) for k, v in out.items()})

    @property
    def num(self) -> int:
        return int(self.joints.shape[0])


def _rotvec_to_quat(v: np.ndarray) -> np.ndarray:
    """(..., 3) axis-angle -> (..., 4) unit quaternions wxyz."""
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(x/2)/x, with its Taylor series near 0
    small = angle < 1e-6
    k = np.where(small, 0.5 - angle**2 / 48.0, np.sin(half) / np.where(small, 1.0, angle))
    return np.concatenate([np.cos(half), k * v], axis=-1)


def rotation_distance_sq(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Squared geodesic angle (rad^2) between axis-angles ``a`` and ``b`` (broadcast), over the last axis."""
    qa, qb = _rotvec_to_quat(a), _rotvec_to_quat(b)
    dot = np.clip(np.abs(np.sum(qa * qb, axis=-1)), 0.0, 1.0)
    return (2.0 * np.arccos(dot)) ** 2


def _sq(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sum of squared differences over all axes but the first (candidates)."""
    d = np.asarray(a) - np.asarray(b)
    return np.sum(d.reshape(d.shape[0], -1) ** 2, axis=1)


def _ref(x: np.ndarray) -> np.ndarray:
    """A reference array with a leading axis of 1, so it broadcasts against ``(C, ...)``."""
    return x[None] if x.ndim and x.shape[0] != 1 else x


def _check(sim: Features, ref: Features) -> None:
    c = sim.num
    for name, shape in (
        ("rot", (NUM_ROT, 3)),
        ("ang_vel", (NUM_ROT, 3)),
        ("joints", (NUM_JOINTS, 3)),
        ("joint_vel", (NUM_JOINTS, 3)),
        ("com", (3,)),
        ("com_vel", (3,)),
        ("ang_mom", (3,)),
    ):
        s, r = getattr(sim, name), getattr(ref, name)
        if s.shape != (c, *shape):
            raise MoconError(f"candidate features: '{name}' must be ({c}, {shape}), got {s.shape}")
        if r.shape not in (shape, (1, *shape)):
            raise MoconError(f"reference features: '{name}' must be {shape}, got {r.shape}")


def loss_tra(sim: Features, ref: Features) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. L_tra, its joint term split at the root: (pose term (C,) rad^2 summed over 18 rotations,
    root-relative joint term ``sum_j ||(j_j - r) - (j~_j - r~)||^2`` (C,) m^2, root-position term
    ``||r - r~||^2`` (C,) m^2), ``r = j_0`` the root (pelvis) joint."""
    pose = np.sum(rotation_distance_sq(sim.rot, _ref(ref.rot)), axis=1)
    r, rr = sim.joints[:, :1], _ref(ref.joints)[:, :1]
    return pose, _sq(sim.joints - r, _ref(ref.joints) - rr), _sq(r, rr)


def loss_dyn(sim: Features, ref: Features) -> tuple[np.ndarray, np.ndarray]:
    """Eq. L_dyn: (angular-velocity term (C,) (rad/s)^2, joint linear-velocity term (C,) (m/s)^2)."""
    return _sq(sim.ang_vel, _ref(ref.ang_vel)), _sq(sim.joint_vel, _ref(ref.joint_vel))


def planar_ee_vectors(joints: np.ndarray, com: np.ndarray) -> np.ndarray:
    """d^m = (j^m - j^CoM)|_{z=0} for the end effectors: (C, 24, 3), (C, 3) -> (C, 5, 3), z = 0."""
    d = joints[:, list(END_EFFECTORS)] - com[:, None, :]
    d[..., 2] = 0.0
    return d


def loss_ban(sim: Features, ref: Features) -> tuple[np.ndarray, np.ndarray]:
    """Eq. L_ban: (sum_m ||d^m - d~^m||^2 (C,) m^2, ||jdot^CoM - jdot~^CoM||^2 (C,) (m/s)^2)."""
    d_sim = planar_ee_vectors(sim.joints, sim.com)
    d_ref = planar_ee_vectors(_ref(ref.joints), _ref(ref.com))
    return _sq(d_sim, d_ref), _sq(sim.com_vel, _ref(ref.com_vel))


def loss_ang_mom(sim: Features, ref: Features) -> np.ndarray:
    """L_mom = ||h - h~||^2 (C,) (m^2/s)^2, h the centroidal angular momentum per unit mass."""
    return _sq(sim.ang_mom, _ref(ref.ang_mom))


def loss_reproj(
    keypoints3d: np.ndarray,
    keypoints2d: np.ndarray,
    confidence: np.ndarray,
    camera: Camera,
    pixels_per_metre: float = 1.0,
) -> np.ndarray:
    """Eq. L_reproj: sum_k sigma_k ||Pi(x_k) - p_k||^2 / s^2 (C,): m^2 with ``s = pixels_per_metre``
    the image scale at the person (:meth:`Camera.pixels_per_metre`), px^2 with the default 1.

    keypoints3d (C, 17, 3) world, keypoints2d (17, 2) pixels, confidence (17,) (sigma; 0 = missing).
    Non-finite detections count as missing.
    """
    kp2 = np.asarray(keypoints2d, dtype=np.float64)
    conf = np.asarray(confidence, dtype=np.float64)
    if kp2.shape != (NUM_KEYPOINTS, 2) or conf.shape != (NUM_KEYPOINTS,):
        raise MoconError(
            f"2D keypoints must be ({NUM_KEYPOINTS}, 2) with ({NUM_KEYPOINTS},) confidences, "
            f"got {kp2.shape} and {conf.shape}"
        )
    ok = np.isfinite(kp2).all(axis=1) & np.isfinite(conf)
    conf = np.where(ok, conf, 0.0)
    kp2 = np.where(ok[:, None], kp2, 0.0)
    if not (np.isfinite(pixels_per_metre) and pixels_per_metre > 0):
        raise MoconError(f"L_reproj: the image scale must be a positive number of pixels per metre, "
                         f"got {pixels_per_metre}")  # fmt: skip
    uv = camera.project(keypoints3d)  # (C, 17, 2)
    return np.sum(conf[None] * np.sum((uv - kp2[None]) ** 2, axis=-1), axis=1) / pixels_per_metre**2


def loss_slide(joints: np.ndarray, start: np.ndarray, planted: np.ndarray) -> np.ndarray:
    """sum over planted feet f and their joints i of ||(j_i - j^0_i)|_xy||^2 (C,) m^2: how far a foot
    that the reference keeps planted slid during the frame (``j^0``: the start state's joints).

    joints, start (C, 24, 3); planted (2,) bool for the left and right foot (:data:`FOOT_JOINTS`).
    """
    out = np.zeros(joints.shape[0])
    for f, idx in enumerate(FOOT_JOINTS):
        if planted[f]:
            d = joints[:, list(idx), :2] - start[:, list(idx), :2]
            out += np.sum(d.reshape(d.shape[0], -1) ** 2, axis=1)
    return out


def weights_from(config: Mapping[str, float]) -> dict[str, float]:
    """The term weights, checked: every term of :data:`TERMS` must be a finite number >= 0."""
    out = {}
    for term in TERMS:
        if term not in config:
            raise MoconError(f"control config: 'weights' is missing '{term}'")
        w = float(config[term])
        if not (np.isfinite(w) and w >= 0):
            raise MoconError(f"control config: weight '{term}' must be a finite number >= 0, got {w}")
        out[term] = w
    return out


def loss_terms(
    sim: Features,
    ref: Features,
    keypoints2d: np.ndarray | None = None,
    confidence: np.ndarray | None = None,
    camera: Camera | None = None,
    start: np.ndarray | None = None,
    planted: np.ndarray | None = None,
    scale: float = 1.0,
) -> dict[str, np.ndarray]:
    """All unweighted terms of L_sam, each (C,). ``reproj`` is zero without keypoints and camera; ``scale``
    is its image scale at the person (px/m, :meth:`Camera.pixels_per_metre`)."""
    _check(sim, ref)
    terms: dict[str, np.ndarray] = {}
    terms["tra_pose"], terms["tra_joints"], terms["tra_root"] = loss_tra(sim, ref)
    terms["dyn_pose"], terms["dyn_joints"] = loss_dyn(sim, ref)
    terms["ban_ee"], terms["ban_com_vel"] = loss_ban(sim, ref)
    terms["ban_ang_mom"] = loss_ang_mom(sim, ref)
    terms["root_rot"] = rotation_distance_sq(sim.rot[:, 0], _ref(ref.rot)[:, 0])
    if start is not None and planted is not None:
        terms["foot_slide"] = loss_slide(sim.joints, start, planted)
    else:
        terms["foot_slide"] = np.zeros(sim.num)
    if keypoints2d is not None and camera is not None:
        if sim.keypoints is None:
            raise MoconError("L_reproj needs the candidates' 3D keypoints")
        conf = np.ones(NUM_KEYPOINTS) if confidence is None else confidence
        terms["reproj"] = loss_reproj(sim.keypoints, keypoints2d, conf, camera, scale)
    else:
        terms["reproj"] = np.zeros(sim.num)
    return terms


def loss_sam(terms: Mapping[str, np.ndarray], weights: Mapping[str, float]) -> np.ndarray:
    """Eq. L_sam: the weighted sum of the terms, (C,)."""
    total = np.zeros_like(np.asarray(terms[TERMS[0]], dtype=np.float64))
    for term in TERMS:
        total = total + weights[term] * terms[term]
    return total
