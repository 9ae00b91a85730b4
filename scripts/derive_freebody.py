"""Derive FreeBody's linear shape space from the ``anny`` body model.

Command (from the repository root; needs the ``derive`` extra, i.e. ``anny==0.6.2``; ~70 s on
2 CPU cores; the first ``anny`` load builds its cache in ~/.cache/anny for ~1 minute more)::

    .venv/bin/python scripts/derive_freebody.py

It writes ``src/mocon/body/data/freebody.npz`` (committed; FreeBody reads it and never imports anny).

Method
------
1. Sample ``N_TRAIN`` anny phenotypes (gender, age, muscle, weight, height, proportions), uniform in
   [0, 1] except age, uniform in ``AGE_RANGE`` (teenagers to old adults; anny's age 1/3 is a child,
   2/3 a young adult, 1 old), and height, uniform in ``HEIGHT_RANGE`` (anny's height 1 is ~2.3 m).
2. Pose each anny body into the SMPL T-pose (anny's rest is an A-pose with bent elbows): with anny's
   ``world-orient`` pose parameterization every anny bone gets a world rotation ``C_b``; the upper arm
   bones get the minimal rotation taking the shoulder->elbow direction to +-X (horizontal, sideways),
   the forearm and hand bones additionally the minimal rotation that straightens the elbow
   (forearm direction onto the upper arm direction) first. Everything else keeps its rest rotation.
3. In that T-pose, read (a) the 24 SMPL-tree joints from anny's bone heads (``JOINT_FROM_BONES``),
   (b) the COCO-17 keypoints from anny's shipped COCO vertex regressor, as offsets from their parent
   joint ``skeleton.COCO17_PARENT``, (c) per-joint segment boxes from the vertices skinned mostly to
   the bones of that SMPL joint (``SEGMENT_BONES``; robust 1st/99th percentiles), (d) the stature
   (top of the head to the sole).
4. Convert to SMPL's canonical frame. anny is Z-up, faces -Y, the person's left is +X; SMPL is Y-up,
   faces +Z, left +X: ``p_smpl = M p_anny`` with ``M = [[1,0,0],[0,0,1],[0,-1,0]]`` (a rotation).
5. PCA over the stacked features (joints and keypoint offsets weighted 1, boxes ``BOX_WEIGHT``),
   ``NUM_BETAS = 10`` whitened components: beta = 0 is the mean body and beta ~ N(0, I) over the
   sampled population.
6. A least-squares map from the 6 phenotype parameters to beta (``FreeBody.shape_from_phenotype``),
   linear in the tensor product of anny's per-parameter piecewise-linear interpolation weights (anny's
   blend-shape weights are such products, so this is nearly exact).
7. Accuracy against anny itself on ``N_TEST`` held-out phenotypes (another random seed), at rest and in
   random poses (anny posed with the same world rotations, composed with its T-pose correction); the
   numbers are stored in the file (``accuracy_*``) and printed.

SMPL joint <- anny bone heads (the joint's rotation moves the listed segment bones):

=============== ======================= ==================================================
SMPL joint      position (anny bone head) segment bones (rotate with the joint)
=============== ======================= ==================================================
pelvis          root                    root, pelvis.L/R, spine05, spine04
left_hip        upperleg01.L            upperleg01.L, upperleg02.L
left_knee       lowerleg01.L            lowerleg01.L, lowerleg02.L
left_ankle      foot.L                  foot.L
left_foot       mean of toe1..5-1.L     toe*.L
spine1          spine03                 spine03
spine2          spine02                 spine02
spine3          spine01                 spine01
neck            neck01                  neck01, neck02, neck03
head            head                    head, eye.L/R
left_collar     clavicle.L              clavicle.L, shoulder01.L
left_shoulder   upperarm01.L            upperarm01.L, upperarm02.L
left_elbow      lowerarm01.L            lowerarm01.L, lowerarm02.L
left_wrist      wrist.L                 wrist.L, metacarpal*.L
left_hand       finger3-1.L             finger*.L
=============== ======================= ==================================================

(right side alike with ``.R``.) Link boxes: the fixed end joints merge into their parent's link in the
physical character, so the ankle and foot joints share the box of the whole foot (foot and toe bones)
and the wrist and hand joints the box of the whole hand, each relative to its own joint.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import roma
import torch

from mocon.body.skeleton import COCO17_NAMES, COCO17_PARENT, JOINT_NAMES, NUM_JOINTS, NUM_KEYPOINTS

OUT = Path(__file__).resolve().parents[1] / "src" / "mocon" / "body" / "data" / "freebody.npz"
PHENOTYPES = ("gender", "age", "muscle", "weight", "height", "proportions")
AGE_RANGE = (0.45, 1.0)
HEIGHT_RANGE = (0.0, 0.75)  # anny height 0 ~ 1.3 m, 0.75 ~ 2.05 m, 1 ~ 2.3 m tall adults
SAMPLED_RANGE = {"age": AGE_RANGE, "height": HEIGHT_RANGE}
NUM_BETAS = 10
N_TRAIN = 4000
N_TEST = 200
BOX_WEIGHT = 0.5
BATCH = 50
SEED_TRAIN = 0
SEED_TEST = 12345
# anny frame -> SMPL canonical frame
M_ANNY_TO_SMPL = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def _sided(names: list[str], side: str) -> list[str]:
    return [n.replace("{s}", side) for n in names]


def joint_position_bones() -> dict[str, list[str]]:
    """SMPL joint name -> anny bones whose heads are averaged to give the joint position."""
    m = {
        "pelvis": ["root"],
        "spine1": ["spine03"],
        "spine2": ["spine02"],
        "spine3": ["spine01"],
        "neck": ["neck01"],
        "head": ["head"],
    }
    for side, s in (("left", "L"), ("right", "R")):
        m[f"{side}_hip"] = [f"upperleg01.{s}"]
        m[f"{side}_knee"] = [f"lowerleg01.{s}"]
        m[f"{side}_ankle"] = [f"foot.{s}"]
        m[f"{side}_foot"] = [f"toe{k}-1.{s}" for k in range(1, 6)]
        m[f"{side}_collar"] = [f"clavicle.{s}"]
        m[f"{side}_shoulder"] = [f"upperarm01.{s}"]
        m[f"{side}_elbow"] = [f"lowerarm01.{s}"]
        m[f"{side}_wrist"] = [f"wrist.{s}"]
        m[f"{side}_hand"] = [f"finger3-1.{s}"]
    return m


def bone_segment(label: str) -> str:
    """The SMPL joint whose rotation moves anny bone ``label``."""
    if label in ("root", "spine05", "spine04") or label.startswith("pelvis."):
        return "pelvis"
    if label in ("spine03", "spine02", "spine01"):
        return {"spine03": "spine1", "spine02": "spine2", "spine01": "spine3"}[label]
    if label.startswith("neck"):
        return "neck"
    if label == "head" or label.startswith("eye."):
        return "head"
    side = {"L": "left", "R": "right"}[label.split(".")[-1]]
    base = label.split(".")[0]
    table = {
        "upperleg01": "hip",
        "upperleg02": "hip",
        "lowerleg01": "knee",
        "lowerleg02": "knee",
        "foot": "ankle",
        "clavicle": "collar",
        "shoulder01": "collar",
        "upperarm01": "shoulder",
        "upperarm02": "shoulder",
        "lowerarm01": "elbow",
        "lowerarm02": "elbow",
        "wrist": "wrist",
    }
    if base in table:
        return f"{side}_{table[base]}"
    if base.startswith("toe"):
        return f"{side}_foot"
    if base.startswith("metacarpal"):
        return f"{side}_wrist"
    if base.startswith("finger"):
        return f"{side}_hand"
    raise ValueError(f"unmapped anny bone {label}")


# Box groups: the vertices of foot+toes and of wrist+metacarpals+fingers form one box each.
BOX_GROUP = {"left_ankle": "left_foot", "right_ankle": "right_foot", "left_wrist": "left_hand",
             "right_wrist": "right_hand"}


class AnnyRig:
    """anny model + the maps to the SMPL tree, used by the derivation and by the accuracy test."""

    def __init__(self) -> None:
        import anny

        self.model = anny.Anny(phenotypes="default")
        assert list(self.model.phenotype_labels) == list(PHENOTYPES), self.model.phenotype_labels
        self.kp = anny.KeypointsRegressor.coco(self.model, labels=list(COCO17_NAMES))
        labels = list(self.model.bone_labels)
        self.labels = labels
        self.bone_seg = torch.tensor([JOINT_NAMES.index(bone_segment(b)) for b in labels])
        pos = joint_position_bones()
        self.joint_bones = [[labels.index(b) for b in pos[name]] for name in JOINT_NAMES]
        # per-vertex dominant box joint
        w = self.model.vertex_bone_weights.double()  # (V, K)
        idx = self.model.vertex_bone_indices.long()
        box_of_joint = torch.tensor([JOINT_NAMES.index(BOX_GROUP.get(n, n)) for n in JOINT_NAMES])
        seg = box_of_joint[self.bone_seg[idx]]  # (V, K)
        acc = torch.zeros(w.shape[0], NUM_JOINTS, dtype=torch.float64)
        acc.scatter_add_(1, seg, w)
        self.vertex_box = acc.argmax(1)  # (V,)
        self.box_of_joint = box_of_joint
        self.M = torch.tensor(M_ANNY_TO_SMPL)
        s = {"L": "left", "R": "right"}
        self.upperarm = {s[x]: [labels.index(f"upperarm0{k}.{x}") for k in (1, 2)] for x in "LR"}
        self.forearm_and_hand = {
            s[x]: [i for i, b in enumerate(labels) if b.endswith(f".{x}")
                   and bone_segment(b).split("_")[-1] in ("elbow", "wrist", "hand")]
            for x in "LR"
        }

    def phenotype_tensor(self, phen: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(phen, dtype=torch.float64)

    def rest(self, phen: torch.Tensor) -> dict[str, torch.Tensor]:
        return self.model(pose_parameters=None, phenotype_kwargs=phen)

    def tpose_correction(self, rest: dict[str, torch.Tensor]) -> torch.Tensor:
        """(B, K, 3, 3) world rotations (anny frame) taking anny's rest pose to the T-pose."""
        heads = rest["rest_bone_heads"]
        B, K = heads.shape[:2]
        C = torch.eye(3, dtype=heads.dtype).expand(B, K, 3, 3).clone()
        L = self.labels
        for side, x, sign in (("left", "L", 1.0), ("right", "R", -1.0)):
            sh = heads[:, L.index(f"upperarm01.{x}")]
            el = heads[:, L.index(f"lowerarm01.{x}")]
            wr = heads[:, L.index(f"wrist.{x}")]
            u = el - sh
            f = wr - el
            target = torch.tensor([sign, 0.0, 0.0], dtype=heads.dtype).expand_as(u)
            c_ua = _min_rotation(u, target)
            c_fa = c_ua @ _min_rotation(f, u)
            C[:, self.upperarm[side]] = c_ua[:, None]
            C[:, self.forearm_and_hand[side]] = c_fa[:, None]
        return C

    def pose(self, phen: torch.Tensor, rest: dict[str, torch.Tensor], G: torch.Tensor,
             root_pos: torch.Tensor) -> dict[str, torch.Tensor]:
        """Pose anny with per-bone world rotations G (B, K, 3, 3, anny frame) and root head position."""
        R = rest["rest_bone_poses"][..., :3, :3]
        B, K = R.shape[:2]
        D = torch.zeros(B, K, 4, 4, dtype=R.dtype)
        D[..., :3, :3] = G @ R
        D[..., 3, 3] = 1.0
        D[:, 0, :3, 3] = root_pos
        return self.model(pose_parameters=D, phenotype_kwargs=phen, pose_parameterization="world-orient")

    def smpl_joints(self, bone_poses: torch.Tensor) -> torch.Tensor:
        """(B, 24, 3) SMPL joints, canonical frame, from posed anny bone poses."""
        heads = bone_poses[..., :3, 3]
        j = torch.stack([heads[:, ids].mean(1) for ids in self.joint_bones], dim=1)
        return j @ self.M.T

    def keypoints(self, vertices: torch.Tensor) -> torch.Tensor:
        return self.kp({"vertices": vertices}) @ self.M.T

    def features(self, phen: torch.Tensor) -> dict[str, torch.Tensor]:
        """T-pose features of a batch of phenotypes, canonical frame."""
        rest = self.rest(phen)
        C = self.tpose_correction(rest)
        out = self.pose(phen, rest, C, rest["rest_bone_heads"][:, 0])
        joints = self.smpl_joints(out["bone_poses"])
        kps = self.keypoints(out["vertices"])
        kp_off = kps - joints[:, list(COCO17_PARENT)]
        verts = out["vertices"] @ self.M.T  # (B, V, 3)
        B = verts.shape[0]
        centre = torch.zeros(B, NUM_JOINTS, 3, dtype=verts.dtype)
        half = torch.zeros(B, NUM_JOINTS, 3, dtype=verts.dtype)
        for j in range(NUM_JOINTS):
            g = int(self.box_of_joint[j])
            vs = verts[:, self.vertex_box == g]  # (B, n, 3)
            lo = torch.quantile(vs, 0.01, dim=1)
            hi = torch.quantile(vs, 0.99, dim=1)
            centre[:, j] = 0.5 * (lo + hi) - joints[:, j]
            half[:, j] = 0.5 * (hi - lo)
        stature = verts[..., 1].max(1).values - verts[..., 1].min(1).values
        return {"joints": joints, "kp_offsets": kp_off, "keypoints": kps, "box_center": centre,
                "box_half": half, "stature": stature, "C": C, "rest": rest}


def _min_rotation(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(B, 3, 3) minimal rotation taking direction a onto direction b."""
    a = a / a.norm(dim=-1, keepdim=True)
    b = b / b.norm(dim=-1, keepdim=True)
    axis = torch.cross(a, b, dim=-1)
    s = axis.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    angle = torch.atan2(s, (a * b).sum(-1, keepdim=True))
    return roma.rotvec_to_rotmat(axis / s * angle)


def sample_phenotypes(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    p = rng.uniform(0.0, 1.0, size=(n, len(PHENOTYPES)))
    p[:, PHENOTYPES.index("age")] = rng.uniform(*AGE_RANGE, size=n)
    p[:, PHENOTYPES.index("height")] = rng.uniform(*HEIGHT_RANGE, size=n)
    return p


def anny_anchors() -> list[np.ndarray]:
    """anny's interpolation anchors of each phenotype parameter (anny.models.phenotype)."""
    from anny.models.phenotype import make_phenotype_anchors

    a = make_phenotype_anchors(torch.float64)
    return [a[n].numpy() for n in PHENOTYPES]


def pheno_features(phen: np.ndarray, anchors: list[np.ndarray]) -> np.ndarray:
    from mocon.body.free import phenotype_features

    return np.stack([phenotype_features(p, anchors) for p in np.atleast_2d(phen)])


def stack_features(f: dict[str, torch.Tensor]) -> np.ndarray:
    B = f["joints"].shape[0]
    return np.concatenate(
        [f["joints"].reshape(B, -1), f["kp_offsets"].reshape(B, -1), f["box_center"].reshape(B, -1),
         f["box_half"].reshape(B, -1), f["stature"].reshape(B, 1)], axis=1)


def compute(rig: AnnyRig, phen: np.ndarray) -> np.ndarray:
    feats = []
    with torch.no_grad():
        for i in range(0, len(phen), BATCH):
            feats.append(stack_features(rig.features(rig.phenotype_tensor(phen[i:i + BATCH]))))
    return np.concatenate(feats, 0)


def feature_weights() -> np.ndarray:
    nj, nk = NUM_JOINTS * 3, NUM_KEYPOINTS * 3
    return np.concatenate([np.ones(nj + nk), np.full(2 * nj, BOX_WEIGHT), np.ones(1)])


def random_poses(n: int, seed: int, scale: float = 0.35) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.randn(n, NUM_JOINTS, 3, generator=g, dtype=torch.float64) * scale


def posed_errors(rig: AnnyRig, body, phen: np.ndarray, betas: torch.Tensor, poses: torch.Tensor,
                 trans: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample mean joint / keypoint errors (m) of FreeBody vs anny posed alike (one pose each)."""
    from mocon.body.kinematics import forward_kinematics

    M = rig.M
    pt = rig.phenotype_tensor(phen)
    with torch.no_grad():
        f = rig.features(pt)
        rest = f["rest"]
        # FreeBody world rotations (canonical) of each joint, from FK on anny's own T-pose joints
        _, rots = forward_kinematics(poses, trans, f["joints"])
        G = M.T @ rots[:, rig.bone_seg] @ M  # (B, K, 3, 3) anny frame
        G = G @ f["C"]
        root = rest["rest_bone_heads"][:, 0] + trans @ M  # M^T t, row vectors
        out = rig.pose(pt, rest, G, root)
        ja = rig.smpl_joints(out["bone_poses"])
        ka = rig.keypoints(out["vertices"])
        je, ke = [], []
        for i in range(len(phen)):
            o = body.forward(poses[i:i + 1], trans[i:i + 1], betas[i])
            je.append((o.joints[0] - ja[i]).norm(dim=-1).mean().item())
            ke.append((o.keypoints[0] - ka[i]).norm(dim=-1).mean().item())
    return np.array(je), np.array(ke)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-train", type=int, default=N_TRAIN)
    ap.add_argument("--n-test", type=int, default=N_TEST)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    torch.set_num_threads(2)
    t0 = time.time()
    rig = AnnyRig()
    print(f"anny loaded in {time.time() - t0:.1f}s")

    phen = sample_phenotypes(args.n_train, SEED_TRAIN)
    X = compute(rig, phen)
    print(f"{len(X)} training bodies, {X.shape[1]} features, {time.time() - t0:.1f}s")
    w = feature_weights()
    mean = X.mean(0)
    Y = (X - mean) * w
    _, s, vt = np.linalg.svd(Y, full_matrices=False)
    sigma = s / np.sqrt(len(X) - 1)
    explained = (sigma**2) / (sigma**2).sum()
    print("explained variance of the 10 betas:", np.round(explained[:NUM_BETAS], 4),
          "total", explained[:NUM_BETAS].sum().round(5))
    basis = sigma[:NUM_BETAS, None] * vt[:NUM_BETAS] / w  # (10, F): X = mean + beta @ basis
    encoder = vt[:NUM_BETAS].T * w[:, None] / sigma[None, :NUM_BETAS]  # beta = (X - mean) @ encoder
    betas_train = (X - mean) @ encoder
    anchors = anny_anchors()
    A = pheno_features(phen, anchors)
    pheno_coef, *_ = np.linalg.lstsq(A, betas_train, rcond=None)  # (28, 10)

    data = {
        "mean": mean, "basis": basis, "encoder": encoder, "pheno_coef": pheno_coef,
        "phenotype_names": np.array(PHENOTYPES), "age_range": np.array(AGE_RANGE),
        "pheno_anchors": np.concatenate(anchors), "pheno_anchor_counts": np.array([len(a) for a in anchors]),
        "phenotype_range": np.array([SAMPLED_RANGE.get(n, (0.0, 1.0)) for n in PHENOTYPES]),
        "explained_variance": explained[:NUM_BETAS], "n_train": np.array(len(X)),
        "anny_version": np.array(__import__("anny").__version__),
    }
    # Held-out accuracy
    from mocon.body.free import FreeBody

    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.out, **data)
    body = FreeBody(args.out)
    phen_t = sample_phenotypes(args.n_test, SEED_TEST)
    Xt = compute(rig, phen_t)
    nj = NUM_JOINTS * 3
    nk = NUM_KEYPOINTS * 3
    res = {}
    routes = (("encoded", (Xt - mean) @ encoder), ("phenotype", pheno_features(phen_t, anchors) @ pheno_coef))
    for name, bt in routes:
        rec = mean + bt @ basis
        dj = np.linalg.norm((rec[:, :nj] - Xt[:, :nj]).reshape(-1, NUM_JOINTS, 3), axis=-1)
        dk = np.linalg.norm((rec[:, nj:nj + nk] - Xt[:, nj:nj + nk]).reshape(-1, NUM_KEYPOINTS, 3), axis=-1)
        res[f"rest_joint_mm_{name}"] = 1000 * dj.mean()
        res[f"rest_joint_max_mm_{name}"] = 1000 * dj.max()
        res[f"rest_kp_offset_mm_{name}"] = 1000 * dk.mean()
        res[f"stature_mm_{name}"] = 1000 * np.abs(rec[:, -1] - Xt[:, -1]).mean()
        bt_t = torch.as_tensor(bt)
        poses = random_poses(len(phen_t), SEED_TEST)
        trans = torch.randn(len(phen_t), 3, dtype=torch.float64, generator=torch.Generator().manual_seed(1))
        je, ke = [], []
        for i in range(0, len(phen_t), BATCH):
            sl = slice(i, i + BATCH)
            a, b = posed_errors(rig, body, phen_t[sl], bt_t[sl], poses[sl], trans[sl])
            je.append(a)
            ke.append(b)
        res[f"posed_joint_mm_{name}"] = 1000 * np.concatenate(je).mean()
        res[f"posed_kp_mm_{name}"] = 1000 * np.concatenate(ke).mean()
    for k, v in res.items():
        print(f"{k:32s} {v:8.2f}")
        data[f"accuracy_{k}"] = np.array(v)
    np.savez_compressed(args.out, **data)
    print(f"wrote {args.out} ({args.out.stat().st_size / 1024:.0f} KiB) in {time.time() - t0:.1f}s")


if __name__ == "__main__":
    main()
