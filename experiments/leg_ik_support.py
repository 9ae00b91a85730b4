"""Support geometry of DeepMimic clips on the simulated FreeBody character, with and without the
foot-preserving retarget (not part of the tests).

    python experiments/leg_ik_support.py [--clips walk run kick ...]

Variants: ``dmrest`` (``load_deepmimic(clip)``: DeepMimic's proportions, posed on FreeBody), ``dir``
(``rest=character.rest_joints``: bone directions only) and ``ik`` (``body=FreeBody``: leg IK). For each,
on the reference states grounded as the tracker grounds them (lowest ankle-box point at z = 0), over the
clip's single-support frames (from DeepMimic's own ankles, the same frames for every variant): the signed
distance (mm, > 0 inside) of the reference CoM's ground projection to that foot box's footprint (convex
hull of its corners), its min / mean and the share of single-support frames with the CoM outside; the
same for the lateral margin alone (across the stance foot's long axis: the CoM's distance inside the
nearer side edge); for walk also the number of experiments/diagnose_tracking.py (6): frames 3-17, CoM y
minus the right foot's inner edge (> 0 outside).
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np
from scipy.spatial import ConvexHull

from mocon.body import load_body_model
from mocon.control.dynamics import SimDynamics
from mocon.formats.deepmimic import DM_LINKS, clip_forward_kinematics, load_deepmimic, read_clip

CONTACT, LIFTED = 0.03, 0.05  # m: a foot is down below CONTACT, up above LIFTED


def signed_distance(p: np.ndarray, poly: np.ndarray) -> float:
    """Signed distance of 2D point ``p`` to the convex hull of ``poly`` (> 0 inside)."""
    hull = ConvexHull(poly)
    v = poly[hull.vertices]
    dists = []
    for a, b in zip(v, np.roll(v, -1, axis=0), strict=True):
        ab = b - a
        u = np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0)
        dists.append(np.linalg.norm(p - (a + u * ab)))
    inside = (hull.equations[:, :2] @ p + hull.equations[:, 2] <= 0).all()
    return min(dists) if inside else -min(dists)


def foot_corners(dyn: SimDynamics, states: np.ndarray, off: float) -> np.ndarray:
    """(T, 2, 8, 3) world corners of the left / right ankle boxes, grounded by ``off``."""
    m = dyn.sim.model
    d = mujoco.MjData(m)
    geoms = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in ("left_ankle", "right_ankle")]
    unit = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)], dtype=np.float64)
    out = np.empty((len(states), 2, 8, 3))
    for t, s in enumerate(states):
        qpos, _ = dyn.sim.map.to_mujoco(s)
        qpos = qpos.copy()
        qpos[2] -= off
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        for i, g in enumerate(geoms):
            out[t, i] = d.geom_xpos[g] + (unit * m.geom_size[g]) @ d.geom_xmat[g].reshape(3, 3).T
    return out


def source_single_support(clip: str, fps: float = 30.0) -> np.ndarray:
    """(T, 2) bool: left / right foot the only one planted, from DeepMimic's own ankles (height within
    3 cm of the clip's lowest ankle, horizontal speed < 0.4 m/s; the other foot not planted), at ``fps``."""
    c = read_clip(clip)
    pos, _ = clip_forward_kinematics(c.frames)
    ank = pos[:, [DM_LINKS.index("left_ankle"), DM_LINKS.index("right_ankle")]]  # Y-up
    times = c.times
    t_out = np.minimum(times[0] + np.arange(int(np.floor((times[-1] - times[0]) * fps + 1e-2)) + 1) / fps,
                       times[-1])  # fmt: skip
    a = np.stack([np.stack([np.interp(t_out, times, ank[:, f, k]) for k in range(3)], -1) for f in range(2)])
    speed = np.linalg.norm(np.gradient(a[..., [0, 2]], 1.0 / fps, axis=1), axis=-1)
    planted = ((a[..., 1] < a[..., 1].min() + 0.03) & (speed < 0.4)).T  # (T, 2)
    return planted & ~planted[:, ::-1]


def measure(dyn: SimDynamics, ref, single: np.ndarray | None = None) -> dict[str, float]:
    rs = dyn.reference_states(ref)
    off = dyn.ground_offset(rs) or 0.0
    com = dyn.features(rs).com.copy()
    com[:, 2] -= off
    corners = foot_corners(dyn, rs, off)
    low = corners[..., 2].min(-1)  # (T, 2)
    down = low < CONTACT
    if single is None:
        single = down & (low > LIFTED)[:, ::-1]
    margins, lateral = [], []
    for t in np.nonzero(single[: len(low)].any(1))[0]:
        f = int(np.argmax(single[t]))
        margins.append(signed_distance(com[t, :2], corners[t, f, :, :2]))
        long = corners[t, f, 1, :2] - corners[t, f, 0, :2]  # along the box's z (the foot's length)
        side = np.array([-long[1], long[0]]) / np.linalg.norm(long)
        y = corners[t, f, :, :2] @ side
        c = com[t, :2] @ side
        lateral.append(min(c - y.min(), y.max() - c))
    m, lat = np.array(margins) * 1000, np.array(lateral) * 1000
    out = {"single": len(m), "min": m.min() if len(m) else np.nan, "mean": m.mean() if len(m) else np.nan,
           "outside": float((m < 0).mean()) if len(m) else np.nan,
           "lat_min": lat.min() if len(m) else np.nan, "lat_mean": lat.mean() if len(m) else np.nan,
           "lat_out": float((lat < 0).mean()) if len(m) else np.nan}  # fmt: skip
    if ref.num_frames >= 18:
        gaps = [com[t, 1] - corners[t, 1, :, 1].max() for t in range(3, 18)]
        out["diag6"] = (min(gaps) * 1000, max(gaps) * 1000)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--clips", nargs="+", default=["walk", "run", "kick"])
    a = ap.parse_args()
    body = load_body_model("free")
    dyn = SimDynamics.create(body, nthread=1)
    for clip in a.clips:
        refs = {
            "dmrest": load_deepmimic(clip, fps=30),
            "dir": load_deepmimic(clip, fps=30, rest=dyn.character.rest_joints),
            "ik": load_deepmimic(clip, fps=30, body=body),
        }
        for name, ref in refs.items():
            r = measure(dyn, ref, source_single_support(clip))
            diag = f" walk-diag(6) {r['diag6'][0]:.0f}..{r['diag6'][1]:.0f} mm" if clip == "walk" else ""
            print(
                f"{clip:9s} {name:6s}: single-support frames {r['single']:3d}, CoM-to-footprint margin "
                f"min {r['min']:6.1f} mean {r['mean']:6.1f} mm, outside {100 * r['outside']:5.1f}%; "
                f"lateral min {r['lat_min']:6.1f} mean {r['lat_mean']:6.1f} mm, "
                f"outside {100 * r['lat_out']:5.1f}%{diag}",
                flush=True,
            )
    dyn.close()


if __name__ == "__main__":
    main()
