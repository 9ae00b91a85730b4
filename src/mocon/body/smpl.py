"""SMPLBody: the SMPL body model via ``smplx`` (model_id ``"smpl"``), used when SMPL files are given.

The model files are licensed by the Max Planck Institute and never shipped: the user points to a
``.pkl`` or ``.npz`` in SMPL's layout (keys ``v_template``, ``f``, ``J_regressor``, ``weights``,
``posedirs``, ``shapedirs``, ``kintree_table``) or to a folder holding ``SMPL_<GENDER>.pkl`` /
``.npz`` (smplx's naming) or the original ``basicModel_*`` / ``basicmodel_*`` files. The original
pickles store chumpy arrays; they are read without chumpy.

Joints: ``J_regressor`` applied to the shaped template, posed by plain forward kinematics (the same
as SMPL's LBS joints and as ``mocon.body.kinematics``). Vertices: ``smplx.lbs.lbs`` (with the pose
blend shapes).

COCO-17 keypoints: nose, eyes and ears are the standard SMPL vertices (smplx's ``VERTEX_IDS``:
nose 332, right eye 6260, left eye 2800, right ear 4071, left ear 583); shoulders, elbows, wrists,
hips, knees and ankles are the SMPL joints 16/17, 18/19, 20/21, 1/2, 4/5 and 7/8.

Link boxes: each vertex goes to the joint with its largest skinning weight; as in FreeBody, the
vertices of the ankle and foot joints form one foot box (given to both joints, each relative to its
own position) and those of the wrist and hand joints one hand box. Robust 1st/99th percentiles.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mocon.body.kinematics import forward_kinematics
from mocon.body.model import BodyModel, BodyOutput, LinkBoxes
from mocon.body.skeleton import JOINT_INDEX, NUM_JOINTS, PARENTS
from mocon.errors import MoconError

# COCO-17 from SMPL: ("v", vertex id) or ("j", joint index), in skeleton.COCO17_NAMES order.
COCO17_FROM_SMPL: tuple[tuple[str, int], ...] = (
    ("v", 332),  # nose
    ("v", 2800),  # left_eye
    ("v", 6260),  # right_eye
    ("v", 583),  # left_ear
    ("v", 4071),  # right_ear
    ("j", 16),
    ("j", 17),
    ("j", 18),
    ("j", 19),
    ("j", 20),
    ("j", 21),
    ("j", 1),
    ("j", 2),
    ("j", 4),
    ("j", 5),
    ("j", 7),
    ("j", 8),
)
REQUIRED_KEYS = ("v_template", "f", "J_regressor", "weights", "posedirs", "shapedirs", "kintree_table")
_BOX_GROUP = {JOINT_INDEX["left_ankle"]: JOINT_INDEX["left_foot"],
              JOINT_INDEX["right_ankle"]: JOINT_INDEX["right_foot"],
              JOINT_INDEX["left_wrist"]: JOINT_INDEX["left_hand"],
              JOINT_INDEX["right_wrist"]: JOINT_INDEX["right_hand"]}


class _ChumpyStub:
    """Stands in for chumpy objects when unpickling the original SMPL files."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.__dict__["_state"] = {}

    def __setstate__(self, state: Any) -> None:
        self.__dict__["_state"] = state if isinstance(state, dict) else {"x": state}

    def array(self) -> np.ndarray:
        st = self.__dict__.get("_state", {})
        if "x" not in st:
            raise ValueError("a chumpy object without data")
        return np.asarray(st["x"])


class _Unpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if module.startswith("chumpy"):
            return _ChumpyStub
        return super().find_class(module, name)


def _plain(v: Any) -> Any:
    if isinstance(v, _ChumpyStub):
        return v.array()
    if hasattr(v, "todense") and "scipy.sparse" in str(type(v)):
        return np.asarray(v.todense())
    return v


def find_smpl_file(path: str | Path, gender: str = "neutral") -> Path:
    """The SMPL model file for ``path`` (a file, or a folder searched for the usual names)."""
    p = Path(path).expanduser()
    if p.is_file():
        return p
    if not p.is_dir():
        raise MoconError(f"SMPL model path {p} does not exist (expected a .pkl/.npz file or a folder)")
    g = gender.lower()
    short = {"neutral": "neutral", "male": "m", "female": "f"}.get(g, g)
    candidates = [f"SMPL_{g.upper()}.pkl", f"SMPL_{g.upper()}.npz", f"smpl_{g}.pkl", f"smpl_{g}.npz"]
    for sub in (p, p / "smpl"):
        for c in candidates:
            if (sub / c).is_file():
                return sub / c
        for pattern in (f"basicModel_{short}_lbs_*.pkl", f"basicmodel_{short}_lbs_*.pkl",
                        f"basicModel_{g}_lbs_*.pkl", f"basicmodel_{g}_lbs_*.pkl"):
            hits = sorted(sub.glob(pattern))
            if hits:
                return hits[0]
    raise MoconError(f"no SMPL model file for gender {gender!r} in folder {p} "
                     f"(looked for {', '.join(candidates)} and basicModel_*_lbs_*.pkl)")


def load_smpl_data(path: str | Path) -> dict[str, np.ndarray]:
    """Read and check an SMPL-layout file; raises MoconError naming the file."""
    path = Path(path)
    try:
        if path.suffix == ".npz":
            with np.load(path, allow_pickle=True) as d:
                raw = {k: d[k] for k in d.files}
        else:
            with open(path, "rb") as fh:
                raw = _Unpickler(fh, encoding="latin1").load()
    except Exception as e:  # noqa: BLE001 - any unreadable file is a user error here
        raise MoconError(f"cannot read SMPL model file {path}: {e}") from e
    if not isinstance(raw, dict):
        raise MoconError(f"SMPL model file {path} does not hold a dict of arrays")
    missing = [k for k in REQUIRED_KEYS if k not in raw]
    if missing:
        raise MoconError(f"SMPL model file {path} lacks {', '.join(missing)} "
                         f"(expected the keys {', '.join(REQUIRED_KEYS)})")
    try:
        data = {k: np.asarray(_plain(raw[k])) for k in REQUIRED_KEYS}
    except Exception as e:  # noqa: BLE001
        raise MoconError(f"SMPL model file {path}: unreadable arrays ({e})") from e
    V = data["v_template"].shape[0] if data["v_template"].ndim == 2 else -1
    checks = {
        "v_template": data["v_template"].shape == (V, 3),
        "J_regressor": data["J_regressor"].shape == (NUM_JOINTS, V),
        "weights": data["weights"].shape == (V, NUM_JOINTS),
        "posedirs": data["posedirs"].shape == (V, 3, 9 * (NUM_JOINTS - 1)),
        "shapedirs": data["shapedirs"].ndim == 3 and data["shapedirs"].shape[:2] == (V, 3),
        "f": data["f"].ndim == 2 and data["f"].shape[1] == 3,
        "kintree_table": data["kintree_table"].shape == (2, NUM_JOINTS),
    }
    bad = [k for k, ok in checks.items() if not ok]
    if bad or V < 1:
        shapes = ", ".join(f"{k} {data[k].shape}" for k in bad or ["v_template"])
        raise MoconError(f"SMPL model file {path} is not in SMPL layout (24 joints): {shapes}")
    parents = [int(x) for x in data["kintree_table"][0]]
    parents[0] = -1
    if tuple(parents) != PARENTS:
        raise MoconError(f"SMPL model file {path}: kintree_table is not SMPL's 24-joint tree")
    return data


class SMPLBody(BodyModel):
    """SMPL through smplx, on the same interface as FreeBody."""

    model_id = "smpl"

    def __init__(self, path: str | Path, gender: str = "neutral", num_betas: int = 10) -> None:
        import smplx.lbs

        self._lbs = smplx.lbs.lbs
        self.path = find_smpl_file(path, gender)
        d = load_smpl_data(self.path)
        self.num_betas = int(min(num_betas, d["shapedirs"].shape[2]))
        f64 = torch.float64
        self.v_template = torch.as_tensor(d["v_template"], dtype=f64)
        self.faces = torch.as_tensor(d["f"].astype(np.int64))
        self.shapedirs = torch.as_tensor(d["shapedirs"][:, :, : self.num_betas], dtype=f64)
        self.posedirs = torch.as_tensor(d["posedirs"].reshape(-1, d["posedirs"].shape[-1]).T, dtype=f64)
        self.J_regressor = torch.as_tensor(d["J_regressor"], dtype=f64)
        self.weights = torch.as_tensor(d["weights"], dtype=f64)
        self.parents = torch.as_tensor(PARENTS, dtype=torch.long)
        V = self.v_template.shape[0]
        ids = [i for kind, i in COCO17_FROM_SMPL if kind == "v"]
        if max(ids) >= V:
            raise MoconError(f"SMPL model file {self.path} has {V} vertices; the COCO face keypoints "
                             f"need SMPL's 6890-vertex topology")
        dom = self.weights.argmax(1)
        for a, b in _BOX_GROUP.items():
            dom = torch.where(dom == a, torch.full_like(dom, b), dom)
        self._vertex_box = dom

    def _check_shape(self, shape: torch.Tensor) -> torch.Tensor:
        shape = torch.as_tensor(shape)
        if shape.shape != (self.num_betas,):
            raise ValueError(f"shape must be ({self.num_betas},), got {tuple(shape.shape)}")
        return shape if shape.is_floating_point() else shape.to(torch.float64)

    def shaped_vertices(self, shape: torch.Tensor) -> torch.Tensor:
        """(V, 3) rest (T-pose) vertices of ``shape``."""
        shape = self._check_shape(shape)
        dt = shape.dtype
        return self.v_template.to(dt) + torch.einsum("l,vcl->vc", shape, self.shapedirs.to(dt))

    def rest_joints(self, shape: torch.Tensor) -> torch.Tensor:
        v = self.shaped_vertices(shape)
        return self.J_regressor.to(v.dtype) @ v

    def vertices(self, poses: torch.Tensor, trans: torch.Tensor, shape: torch.Tensor) -> torch.Tensor:
        """(T, V, 3) posed vertices (SMPL LBS with pose blend shapes)."""
        shape = self._check_shape(shape).to(poses.dtype)
        T = poses.shape[0]
        dt = poses.dtype
        verts, _ = self._lbs(shape.expand(T, -1), poses.reshape(T, -1), self.v_template.to(dt),
                             self.shapedirs.to(dt), self.posedirs.to(dt), self.J_regressor.to(dt),
                             self.parents, self.weights.to(dt))
        return verts + trans.unsqueeze(1)

    def forward(self, poses: torch.Tensor, trans: torch.Tensor, shape: torch.Tensor) -> BodyOutput:
        self.check_pose_args(poses, trans)
        shape = self._check_shape(shape).to(poses.dtype)
        joints, rots = forward_kinematics(poses, trans, self.rest_joints(shape))
        verts = self.vertices(poses, trans, shape)
        kps = [verts[:, i] if kind == "v" else joints[:, i] for kind, i in COCO17_FROM_SMPL]
        return BodyOutput(joints=joints, keypoints=torch.stack(kps, dim=1), rotations=rots)

    def link_boxes(self, shape: torch.Tensor) -> LinkBoxes:
        v = self.shaped_vertices(shape)
        j = self.J_regressor.to(v.dtype) @ v
        centre = torch.zeros(NUM_JOINTS, 3, dtype=v.dtype)
        half = torch.full((NUM_JOINTS, 3), 1e-3, dtype=v.dtype)
        for k in range(NUM_JOINTS):
            g = _BOX_GROUP.get(k, k)
            vs = v[self._vertex_box == g]
            if len(vs) == 0:
                continue
            lo = torch.quantile(vs, 0.01, dim=0)
            hi = torch.quantile(vs, 0.99, dim=0)
            centre[k] = 0.5 * (lo + hi) - j[k]
            half[k] = (0.5 * (hi - lo)).clamp_min(1e-3)
        return LinkBoxes(center=centre, half_extents=half)
