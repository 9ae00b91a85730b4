"""The embedded benchmark: real DeepMimic mocap clips seen by virtual cameras, and the real benchmarks
(Human3.6M, GPA, 3DOH, AMASS) turned into the same evaluation cases.

Embedded cases. A DeepMimic clip (:mod:`mocon.formats.deepmimic`, real motion capture shipped in the
``pybullet`` wheel) is set on the ground, posed with FreeBody (the ground truth) and observed by
:func:`mocon.kinematic.synthetic.observe` through :func:`~mocon.kinematic.synthetic.orbit_camera` at
a few azimuths: COCO-17 keypoints with Gaussian pixel noise (``NOISE_PX``) and random drop-outs
(``DROPOUT``). The clips are those held apart from the learned models' training where possible:
the fit's motion prior was trained without walk, run and jump
(:data:`mocon.kinematic.motion_prior.HELD_OUT_CLIPS`), the shipped distribution prior without kick and
jump (:data:`PRIOR_HELD_OUT`, the commit that ships ``prior/data/prior.pt``); jump is held apart from
both, walk and run only from the motion prior, kick only from the distribution prior. Each case records
which models saw its clip (``notes['seen_by']``).

Stairs (group ``stairs``). No DeepMimic clip climbs stairs (lifting a flat walk onto steps would need
the legs re-posed: in double support the feet stand on different treads). The stairs case instead
walks the DeepMimic walk along the top tread of a flight of three 0.15 m steps (:data:`STAIRS`: 0.8 m
treads climbing along +Y, the walk along +X at y = 2 m, 0.45 m above the floor, the steps' risers beside
it): the simulator stands on those stairs (:func:`mocon.kinematic.scene.stairs_terrain`, not the plane
z = 0), the fit's interaction term sees the same boxes as a mesh, and a foot that steps off the tread
falls 0.15 m. The tracker does not ground such a reference (grounding is for the flat plane).

Sizes: ``ci`` is two 12-frame cases (jump, walk) for the test suite; ``full`` (and ``medium``, which
differs in the harness's search settings only) is the whole clips of jump, kick, walk and run, each from
two azimuths, and the stairs walk from one.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from mocon.errors import MoconError
from mocon.eval.datasets.common import Sequence
from mocon.kinematic.camera import Camera
from mocon.motion import Motion

NOISE_PX = 2.0
DROPOUT = 0.05
PRIOR_HELD_OUT: tuple[str, ...] = ("kick", "jump")
EVAL_FPS = 30.0
STAIRS_WALK_Y = 2.0  # m: the stairs walk's mean y, on the middle of the top tread


def stairs_scene():
    """The stairs of the ``stairs`` cases (:class:`mocon.sim.terrain.Stairs`, module text)."""
    from mocon.kinematic.scene import Stairs

    return Stairs(height=0.15, depth=0.8, count=3, width=3.0, origin=(0.0, 0.0, 0.0), yaw=np.pi / 2)


@dataclass
class EvalCase:
    """One sequence to evaluate: the record (at the tracker's 30 Hz, with keypoints and a camera), the
    simulator's terrain (None: the flat ground plane z = 0), the fit's scene mesh (None: the ground plane)
    and the ground-truth reference motion posable with FreeBody (None: the ``gt-reference`` method is
    unavailable for it)."""

    sequence: Sequence
    group: str = "flat"
    terrain: Any = None
    scene: Any = None
    truth: Motion | None = None
    notes: dict[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.sequence.name


def embedded_specs(size: str) -> list[tuple[str, float, int | None, str]]:
    """(clip, camera azimuth in degrees, frames or None for the whole clip, group) of each case."""
    if size == "ci":
        return [("jump", -90.0, 12, "flat"), ("walk", -30.0, 12, "flat")]
    if size in ("full", "medium"):  # the same cases; the harness's sizes differ in search settings
        flat = [(c, az, None, "flat") for c in ("jump", "kick", "walk", "run") for az in (-90.0, -30.0)]
        return flat + [("walk", -90.0, None, "stairs")]
    raise MoconError(f"unknown size {size!r}; choose ci, medium or full")


def embedded_case(clip: str, azimuth: float, frames: int | None, group: str, seed: int = 0) -> EvalCase:
    """One embedded case (module docstring): ``group`` ``flat`` or ``stairs``."""
    from mocon.body import load_body_model
    from mocon.eval.datasets.amass import smpl_sequence
    from mocon.formats.deepmimic import load_deepmimic
    from mocon.kinematic.motion_prior import HELD_OUT_CLIPS
    from mocon.kinematic.scene import stairs_terrain, terrain_height
    from mocon.kinematic.synthetic import observe, orbit_camera, place_on_ground, pose

    if group not in ("flat", "stairs"):
        raise MoconError(f"unknown embedded case group {group!r}; choose flat or stairs")
    body = load_body_model("free")
    motion = load_deepmimic(clip, fps=EVAL_FPS, body=body)
    terrain = None
    if group == "stairs":
        terrain = stairs_terrain(stairs_scene())
        offset = (-float(motion.trans[:, 0].mean()), STAIRS_WALK_Y - float(motion.trans[:, 1].mean()))
        truth = place_on_ground(motion, body, terrain_height(terrain), offset=offset)
    else:
        truth = place_on_ground(motion, body)
    if frames is not None:
        truth = truth.slice(0, min(frames, truth.num_frames))
    joints = pose(truth, body).joints.numpy()
    camera = orbit_camera(joints, azimuth_deg=azimuth)
    name = f"{clip}/az{int(azimuth)}" + ("/stairs" if group == "stairs" else "")
    noise_seed = seed + zlib.crc32(name.encode()) % 10_000
    obs = observe(truth, body, camera, noise_px=NOISE_PX, dropout=DROPOUT, seed=noise_seed)
    seq = smpl_sequence(
        name, truth, joints, "embedded", f"deepmimic:{clip}", keypoints=obs.keypoints, camera=camera
    )
    models = (("motion prior", HELD_OUT_CLIPS), ("prior", PRIOR_HELD_OUT))
    seen = [m for m, held in models if clip not in held]
    notes = {"clip": clip, "azimuth_deg": azimuth, "noise_px": NOISE_PX, "dropout": DROPOUT, "seen_by": seen}
    if group == "stairs":
        notes["terrain"] = "3 steps of 0.15 m, walk along the top tread (0.45 m)"
    return EvalCase(seq, group, terrain=terrain, truth=truth, notes=notes)


def embedded_cases(size: str = "ci", seed: int = 0) -> list[EvalCase]:
    """The embedded benchmark's cases (module docstring)."""
    return [embedded_case(clip, az, frames, group, seed) for clip, az, frames, group in embedded_specs(size)]


# ------------------------------------------------------------------------------------ real datasets
def _slice(seq: Sequence, n: int) -> Sequence:
    n = min(n, seq.num_frames)
    kp = None if seq.keypoints is None else seq.keypoints[:n]
    mo = None if seq.motion is None else seq.motion.slice(0, n)
    return replace(seq, joints=seq.joints[:n], keypoints=kp, motion=mo)


def _virtual_view(seq: Sequence, truth: Motion | None, seed: int) -> tuple[np.ndarray, Camera]:
    """COCO-17 keypoints seen by an orbit camera around the ground-truth pelvis: of the ground-truth
    motion posed with FreeBody when the sequence has one (all 17 keypoints), else of the ground-truth
    joints the sequence maps to COCO-17 (the others missing), with noise and drop-outs."""
    from mocon.eval.datasets.common import to_coco17
    from mocon.kinematic.synthetic import observe, orbit_camera

    d, s = seq.smpl_pairs()
    pelvis = len(s) and s[0] == 0
    centre = seq.joints[:, d[0] : d[0] + 1] if pelvis else seq.joints.mean(axis=1, keepdims=True)
    camera = orbit_camera(centre)
    if truth is not None:
        from mocon.body import load_body_model

        obs = observe(truth, load_body_model("free"), camera, noise_px=NOISE_PX, dropout=DROPOUT, seed=seed)
        return obs.keypoints, camera
    rng = np.random.default_rng(seed)
    pix = camera.project(seq.joints) + rng.normal(0.0, NOISE_PX, size=seq.joints.shape[:2] + (2,))
    conf = np.where(rng.random(seq.joints.shape[:2]) < DROPOUT, 0.0, 1.0)
    kp = to_coco17(pix, seq.to_coco, conf)
    kp[kp[..., 2] == 0, :2] = 0.0
    return kp, camera


def _truth_of(seq: Sequence) -> Motion | None:
    """The sequence's body-model motion as a FreeBody reference (SMPL betas do not carry over)."""
    if seq.motion is None:
        return None
    from mocon.body import load_body_model

    n = load_body_model("free").num_betas
    return replace(seq.motion, shape=np.zeros(n), body_model="free")


def dataset_cases(
    name: str, root: Any, size: str = "ci", max_sequences: int | None = None, seed: int = 0, **options: Any
) -> list[EvalCase]:
    """Cases of a real benchmark (:func:`mocon.eval.datasets.load_dataset`), at 30 Hz; ``ci`` keeps two
    sequences of 12 frames. Sequences without keypoints or a camera are seen by a virtual orbit camera
    (:func:`_virtual_view`; ``notes['observation'] = 'virtual'``).
    A scene mesh goes to the fit's interaction term; the simulator keeps the flat ground."""
    from mocon.eval.datasets import ALIASES, load_dataset

    embedded_specs(size)  # validates the size
    key = ALIASES.get(name.lower(), name.lower())
    if key == "amass" and "body" not in options:
        from mocon.body import load_body_model

        options["body"] = load_body_model("free")
    if max_sequences is None and size == "ci":
        max_sequences = 2
    cases = []
    for i, seq in enumerate(load_dataset(name, root, **options)):
        if max_sequences is not None and i >= max_sequences:
            break
        seq = seq.resample(EVAL_FPS)
        if size == "ci":
            seq = _slice(seq, 12)
        notes: dict[str, Any] = {"observation": "dataset"}
        truth = _truth_of(seq)
        if seq.keypoints is None or seq.camera is None:
            kp, cam = _virtual_view(seq, truth, seed + i)
            seq = replace(seq, keypoints=kp, camera=cam)
            notes["observation"] = "virtual"
        scene = None
        if seq.scene_mesh is not None:
            from mocon.kinematic.scene import load_mesh

            scene = load_mesh(str(seq.scene_mesh))
            if seq.scene_to_world is not None:
                scene.apply_transform(seq.scene_to_world)
            notes["scene"] = str(seq.scene_mesh)
        cases.append(EvalCase(seq, key, scene=scene, truth=truth, notes=notes))
    if not cases:
        raise MoconError(f"{root}: no sequences of {name}")
    return cases
