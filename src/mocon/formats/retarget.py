"""Carrying a source skeleton's motion onto the SMPL 24-joint tree by matching bone directions.

Conventions (shared by every importer):

* The world is Z-up (gravity -Z). A Y-up source world is carried into it by :data:`Y_UP_TO_Z_UP`
  ``W = R_x(+90 deg)``: ``(x, y, z) -> (x, -z, y)``, so up (+Y) becomes +Z and a source's +X stays +X.
* Joint rotations live in SMPL's canonical body frame (+Y up, facing +Z, the person's left +X). A source
  whose rest pose is expressed in another body frame is first re-expressed in this one by a constant
  change of basis ``B`` (``p_src = B p_smpl``): its world link rotations become ``W Q B`` and its rest
  points ``B^T p``. An upright person facing -Y in the Z-up world thus has root orientation
  ``R_x(+90 deg)``; facing +X, ``R_z(+90 deg) R_x(+90 deg)``.
* Rest poses differ (a source may have arms down where SMPL's zero pose is a T-pose). For every SMPL
  joint ``j`` a constant *rest offset* ``A_j`` turns the target's rest bones out of ``j`` onto the
  source's: the rotation of least angle taking ``r_c - r_j`` onto ``s_c - s_j`` for one child ``c``,
  the least-squares (Kabsch) rotation for several (pelvis: hips and spine; a rigid group of joints
  carried by one source link fits its exits together, :func:`rest_offsets`); then

      G_j = S_j A_j            (world orientation of SMPL joint j)
      R_j = G_{p(j)}^T G_j     (its local rotation, what a Motion stores)

  where ``S_j`` is the normalised world rotation of the source link that carries joint ``j``'s segment.
  Every bone then points where the source's bone points: ``G_j (r_c - r_j) || S_j (s_c - s_j)``
  (exactly for one child, in the least-squares sense for several). Where source and target rest poses
  agree ``A = I`` and the local rotation is the source's, conjugated into SMPL's frame; a joint whose bone
  direction is unknown on either side (leaves such as the hands) inherits its parent's offset; a joint
  the source does not drive (``S_j`` all NaN) follows its parent (local rotation identity).
* Translation: ``trans = root_world - r_0`` (the forward kinematics places the pelvis at ``r_0 + trans``).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from mocon.body.skeleton import NUM_JOINTS, PARENTS, children

Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # R_x(+90 deg)


def min_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The 3x3 rotation of least angle that turns direction ``a`` onto direction ``b``."""
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.dot(a, b))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        # opposite directions: half a turn about any axis orthogonal to a
        perp = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return Rotation.from_rotvec(np.pi * perp / np.linalg.norm(perp)).as_matrix()
    return Rotation.from_rotvec(axis / s * np.arctan2(s, c)).as_matrix()


def _kabsch(t: np.ndarray, s: np.ndarray) -> np.ndarray | None:
    """Rotation R minimising sum |R t_i - s_i|^2 over rows; None when the rows are (near) collinear."""
    u, sv, vt = np.linalg.svd(s.T @ t)
    if sv[1] < 1e-9 * max(sv[0], 1e-12):
        return None
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt


def rest_offsets(
    target_rest: np.ndarray, source_rest: np.ndarray, segment_id: np.ndarray | None = None
) -> np.ndarray:
    """(24, 3, 3) rest offsets ``A_j`` (see the module docstring). NaN source points mean unknown.

    Joints carried by the same source link (``segment_id``; e.g. pelvis, spine1, spine2 on
    DeepMimic's root) form one rigid group sharing one offset, fitted (Kabsch, least squares) so that
    the rest vectors from the group's first joint to the joints just outside it (or, for an end group,
    to its other joints) point as the source's do; with a single vector, the rotation of least angle.
    """
    seg = np.arange(NUM_JOINTS) if segment_id is None else np.asarray(segment_id)
    head = list(range(NUM_JOINTS))
    for j in range(1, NUM_JOINTS):
        if seg[j] >= 0 and seg[j] == seg[PARENTS[j]]:
            head[j] = head[PARENTS[j]]
    offsets = np.empty((NUM_JOINTS, 3, 3))
    for j in range(NUM_JOINTS):
        if head[j] != j:
            offsets[j] = offsets[head[j]]
            continue
        offsets[j] = offsets[PARENTS[j]] if j else np.eye(3)
        members = [k for k in range(NUM_JOINTS) if head[k] == j]
        ends = [c for k in members for c in children(k) if head[c] != j] or [k for k in members if k != j]
        vec_t, vec_s = [], []
        for e in ends:
            d_t, d_s = target_rest[e] - target_rest[j], source_rest[e] - source_rest[j]
            if np.isfinite(d_s).all() and np.linalg.norm(d_s) > 1e-6 and np.linalg.norm(d_t) > 1e-6:
                vec_t.append(d_t)
                vec_s.append(d_s)
        if not vec_t:
            continue
        fit = _kabsch(np.array(vec_t), np.array(vec_s)) if len(vec_t) > 1 else None
        offsets[j] = fit if fit is not None else min_rotation(vec_t[0], vec_s[0])
    return offsets


def retarget(
    segment_rot: np.ndarray,
    source_rest: np.ndarray,
    root_pos: np.ndarray,
    target_rest: np.ndarray,
    segment_id: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Local SMPL axis-angles and translation that reproduce a source motion's bone directions.

    Args:
        segment_rot: (T, 24, 3, 3) world rotation (Z-up world, SMPL body frame) of the source link that
            carries each SMPL joint's segment; a joint whose entries are NaN is not driven.
        source_rest: (24, 3) where each SMPL joint sits on the source's rest skeleton, SMPL body frame
            (NaN where the source has no such point).
        root_pos: (T, 3) world position of the source's root (the SMPL pelvis).
        target_rest: (24, 3) rest joints of the skeleton the motion is retargeted to.
        segment_id: (24,) which source link carries each joint (joints sharing one are fitted as one
            rigid group, see :func:`rest_offsets`); default each joint its own.
    Returns:
        poses (T, 24, 3) axis-angle and trans (T, 3).
    """
    t = segment_rot.shape[0]
    offsets = rest_offsets(target_rest, source_rest, segment_id)
    world = np.empty((t, NUM_JOINTS, 3, 3))
    local = np.empty((t, NUM_JOINTS, 3, 3))
    for j in range(NUM_JOINTS):
        p = PARENTS[j]
        driven = np.isfinite(segment_rot[:, j]).all()
        if j == 0 and not driven:
            raise ValueError("the root segment must be driven")
        world[:, j] = segment_rot[:, j] @ offsets[j] if driven else world[:, p]
        local[:, j] = world[:, j] if p < 0 else np.swapaxes(world[:, p], 1, 2) @ world[:, j]
    poses = Rotation.from_matrix(local.reshape(-1, 3, 3)).as_rotvec().reshape(t, NUM_JOINTS, 3)
    trans = np.asarray(root_pos, dtype=np.float64) - target_rest[0]
    return poses, trans


def resample_times(
    poses: np.ndarray, trans: np.ndarray, times: np.ndarray, fps: float
) -> tuple[np.ndarray, np.ndarray]:
    """Resample keyframes at (increasing) ``times`` onto a uniform grid at ``fps`` over the same span.

    Rotations by slerp per joint, translation linearly.
    """
    from scipy.spatial.transform import Slerp

    n_out = int(np.floor((times[-1] - times[0]) * fps + 1e-2)) + 1  # durations are rounded in files
    t_out = times[0] + np.arange(n_out) / fps
    t_out = np.minimum(t_out, times[-1])
    out = np.empty((n_out, poses.shape[1], 3))
    for j in range(poses.shape[1]):
        out[:, j] = Slerp(times, Rotation.from_rotvec(poses[:, j]))(t_out).as_rotvec()
    tr = np.stack([np.interp(t_out, times, trans[:, k]) for k in range(3)], axis=1)
    return out, tr
