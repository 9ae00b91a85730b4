"""FreeBody: the embedded, licence-free body model (model_id ``"free"``).

A linear shape space of the SMPL 24-joint skeleton derived from the ``anny`` body model (Apache-2.0
code, CC0 assets) by ``scripts/derive_freebody.py``; the result is the small file
``body/data/freebody.npz``. anny is not imported at run time.

For a shape ``beta`` (10,), one linear map gives, in SMPL's canonical T-pose frame (+Y up, facing +Z,
the person's left +X, metres): the 24 rest joints, the COCO-17 keypoint offsets from their parent joint
(``skeleton.COCO17_PARENT``), the per-joint link boxes and the stature. ``beta = 0`` is the mean of
the sampled anny population and ``beta ~ N(0, I)`` over it (whitened PCA). Posing is plain forward
kinematics (``mocon.body.kinematics``) with the keypoints rigidly attached to their parent joint, so
SMPL poses mean the same thing: zero pose is the T-pose (arms horizontal along +-X).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from mocon.body.kinematics import forward_kinematics
from mocon.body.model import BodyModel, BodyOutput, LinkBoxes
from mocon.body.skeleton import COCO17_PARENT, NUM_JOINTS, NUM_KEYPOINTS
from mocon.errors import MoconError

DATA_PATH = Path(__file__).resolve().parent / "data" / "freebody.npz"
_NJ = NUM_JOINTS * 3
_NK = NUM_KEYPOINTS * 3
# Feature layout of the shape space (see scripts/derive_freebody.py).
_SLICES = {
    "joints": slice(0, _NJ),
    "kp_offsets": slice(_NJ, _NJ + _NK),
    "box_center": slice(_NJ + _NK, 2 * _NJ + _NK),
    "box_half": slice(2 * _NJ + _NK, 3 * _NJ + _NK),
    "stature": slice(3 * _NJ + _NK, 3 * _NJ + _NK + 1),
}
# anny phenotype defaults used by shape_from_phenotype (age 2/3 is anny's "young adult" anchor).
PHENOTYPE_DEFAULTS = {"gender": 0.5, "age": 2.0 / 3.0, "muscle": 0.5, "weight": 0.5, "height": 0.5,
                      "proportions": 0.5}


def _hat(x: float, anchors: np.ndarray) -> np.ndarray:
    """Piecewise-linear interpolation coefficients of ``x`` on ``anchors`` (clamped to their range)."""
    x = float(np.clip(x, anchors[0], anchors[-1]))
    c = np.zeros(len(anchors))
    i = int(np.clip(np.searchsorted(anchors, x, side="right") - 1, 0, len(anchors) - 2))
    t = (x - anchors[i]) / (anchors[i + 1] - anchors[i])
    c[i], c[i + 1] = 1.0 - t, t
    return c


def phenotype_features(p: np.ndarray, anchors: list[np.ndarray]) -> np.ndarray:
    """Regression features of the phenotype -> beta map: the tensor product of the per-parameter
    piecewise-linear interpolation coefficients on anny's anchors. anny's blend-shape weights are
    such products, so the map is nearly exact (shared with scripts/derive_freebody.py)."""
    f = np.ones(1)
    for x, a in zip(p, anchors, strict=True):
        f = np.kron(f, _hat(x, a))
    return f


class FreeBody(BodyModel):
    """Linear shape space of the SMPL tree derived from anny; see the module docstring."""

    model_id = "free"
    num_betas = 10

    def __init__(self, path: str | Path | None = None) -> None:
        path = Path(path) if path is not None else DATA_PATH
        try:
            with np.load(path) as d:
                self._mean = torch.as_tensor(d["mean"], dtype=torch.float64)
                self._basis = torch.as_tensor(d["basis"], dtype=torch.float64)
                self._encoder = torch.as_tensor(d["encoder"], dtype=torch.float64)
                self._pheno_coef = np.asarray(d["pheno_coef"], dtype=np.float64)
                n_anchor = [int(x) for x in d["pheno_anchor_counts"]]
                flat = np.asarray(d["pheno_anchors"], dtype=np.float64)
                self._anchors = np.split(flat, np.cumsum(n_anchor)[:-1])
                self.phenotype_range = {str(k): (float(lo), float(hi)) for k, lo, hi in
                                        zip(d["phenotype_names"], *np.asarray(d["phenotype_range"]).T,
                                            strict=True)}
                self.phenotype_names: tuple[str, ...] = tuple(str(x) for x in d["phenotype_names"])
                self.accuracy = {k[len("accuracy_"):]: float(d[k]) for k in d.files
                                 if k.startswith("accuracy_")}
        except (OSError, KeyError, ValueError) as e:
            raise MoconError(f"FreeBody data file {path} is missing or invalid: {e}") from e
        if self._basis.shape != (self.num_betas, self._mean.shape[0]):
            raise MoconError(f"FreeBody data file {path}: basis has shape {tuple(self._basis.shape)}")
        self._parent = list(COCO17_PARENT)

    # -- shape space ---------------------------------------------------------------------------
    def _check_shape(self, shape: torch.Tensor) -> torch.Tensor:
        shape = torch.as_tensor(shape)
        if shape.shape[-1:] != (self.num_betas,) or shape.dim() > 2:
            raise ValueError(f"shape must be ({self.num_betas},) or (T, {self.num_betas}), "
                             f"got {tuple(shape.shape)}")
        if not shape.is_floating_point():
            shape = shape.to(torch.float64)
        return shape

    def features(self, shape: torch.Tensor) -> torch.Tensor:
        """The stacked linear features (F,) (or (T, F)) of ``shape``."""
        shape = self._check_shape(shape)
        mean = self._mean.to(shape.dtype)
        return mean + shape @ self._basis.to(shape.dtype)

    def _part(self, shape: torch.Tensor, name: str, n: int | None) -> torch.Tensor:
        f = self.features(shape)[..., _SLICES[name]]
        return f if n is None else f.reshape(*f.shape[:-1], n, 3)

    def rest_joints(self, shape: torch.Tensor) -> torch.Tensor:
        return self._part(shape, "joints", NUM_JOINTS)

    def keypoint_offsets(self, shape: torch.Tensor) -> torch.Tensor:
        """(17, 3) COCO-17 keypoints minus their parent joint in the rest pose (canonical frame)."""
        return self._part(shape, "kp_offsets", NUM_KEYPOINTS)

    def rest_keypoints(self, shape: torch.Tensor) -> torch.Tensor:
        return self.rest_joints(shape)[..., self._parent, :] + self.keypoint_offsets(shape)

    def stature(self, shape: torch.Tensor) -> torch.Tensor:
        """Height (m) from the sole to the top of the head in the rest pose."""
        return self._part(shape, "stature", None)[..., 0]

    def link_boxes(self, shape: torch.Tensor) -> LinkBoxes:
        centre = self._part(shape, "box_center", NUM_JOINTS)
        half = self._part(shape, "box_half", NUM_JOINTS).clamp_min(1e-3)
        return LinkBoxes(center=centre, half_extents=half)

    # -- posing --------------------------------------------------------------------------------
    def forward(self, poses: torch.Tensor, trans: torch.Tensor, shape: torch.Tensor) -> BodyOutput:
        self.check_pose_args(poses, trans)
        shape = self._check_shape(shape).to(poses.dtype)
        rest = self.rest_joints(shape)
        joints, rots = forward_kinematics(poses, trans, rest)
        off = self.keypoint_offsets(shape).expand(poses.shape[0], NUM_KEYPOINTS, 3)
        p = self._parent
        keypoints = joints[:, p] + (rots[:, p] @ off.unsqueeze(-1)).squeeze(-1)
        return BodyOutput(joints=joints, keypoints=keypoints, rotations=rots)

    # -- phenotypes ----------------------------------------------------------------------------
    def shape_from_phenotype(self, **phenotype: float) -> torch.Tensor:
        """beta (10,) for anny phenotype parameters (each in [0, 1]; missing ones take
        ``PHENOTYPE_DEFAULTS``): gender (0 male, 1 female), age (1/3 child, 2/3 young adult, 1 old;
        the shape space was sampled over 0.45..1 and younger ages are raised to 0.45), muscle,
        weight, height (0 ~ 1.3 m, 0.5 ~ 1.8 m, 1 ~ 2.3 m for an adult), proportions. Values are
        clipped to [0, 1]."""
        unknown = set(phenotype) - set(self.phenotype_names)
        if unknown:
            raise MoconError(f"unknown phenotype parameter(s) {sorted(unknown)}; "
                             f"expected some of {list(self.phenotype_names)}")
        p = np.array([float(np.clip(phenotype.get(n, PHENOTYPE_DEFAULTS[n]), 0.0, 1.0))
                      for n in self.phenotype_names])
        lo_age = self.phenotype_range["age"][0]
        p[self.phenotype_names.index("age")] = max(p[self.phenotype_names.index("age")], lo_age)
        return torch.as_tensor(phenotype_features(p, self._anchors) @ self._pheno_coef, dtype=torch.float64)

    def shape_for_stature(self, stature_m: float, **phenotype: float) -> torch.Tensor:
        """beta (10,) of stature ``stature_m`` metres: the anny ``height`` parameter is searched in
        [0, 1] for the other phenotype parameters, and a remaining difference (a stature outside
        what anny reaches) is closed along the minimal-norm beta direction that changes stature."""
        if not 0.3 < stature_m < 2.8:
            raise MoconError(f"stature {stature_m} m is not a plausible human height")
        phenotype.pop("height", None)
        lo, hi = 0.0, 1.0
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if float(self.stature(self.shape_from_phenotype(height=mid, **phenotype))) < stature_m:
                lo = mid
            else:
                hi = mid
        beta = self.shape_from_phenotype(height=0.5 * (lo + hi), **phenotype)
        g = self._basis[:, _SLICES["stature"]][:, 0]
        beta = beta + (stature_m - self.stature(beta)) * g / (g @ g)
        return beta

    def encode(self, joints: torch.Tensor) -> torch.Tensor:
        """Least-squares beta (10,) whose rest joints best match ``joints`` (24, 3)."""
        B = self._basis[:, _SLICES["joints"]].to(joints.dtype)  # (10, 72)
        r = joints.reshape(-1) - self._mean[_SLICES["joints"]].to(joints.dtype)
        return torch.linalg.lstsq(B.T, r.unsqueeze(-1)).solution.squeeze(-1)
