"""Quick numbers for why tracking a DeepMimic clip fails (not part of the tests).

    python experiments/diagnose_tracking.py [--clip walk] [--frames 39]

Prints: (1) reference velocities vs MuJoCo's mj_differentiatePos, (2) the reference's foot clearance on
the character's geometry, (3) open-loop PD from the reference's first state (targets frame t), how far the
root and feet get, (4) the loss terms of the reference itself when simulated one frame from the reference.
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np

from mocon.body import load_body_model
from mocon.control.dynamics import SimDynamics
from mocon.formats.deepmimic import load_deepmimic
from mocon.sim.state import Q_DIM, motion_states

L_FOOT, R_FOOT = 10, 11


def foot_min_z(sim, states):
    """Lowest point of any character geom (and of the ankle geoms) per state, by mj_forward + AABB."""
    m = sim.model
    d = mujoco.MjData(m)
    out = []
    ank = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in ("left_ankle", "right_ankle")]
    for s in states:
        qpos, qvel = sim.map.to_mujoco(s)
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(m, d)
        lows = []
        for g in ank:
            # box corners
            size = m.geom_size[g]
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * size
            pts = d.geom_xpos[g] + corners @ d.geom_xmat[g].reshape(3, 3).T
            lows.append(pts[:, 2].min())
        out.append(lows)
    return np.array(out)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--clip", default="walk")
    ap.add_argument("--frames", type=int, default=0)
    a = ap.parse_args()
    body = load_body_model("free")
    dyn = SimDynamics.create(body, nthread=2)
    sim = dyn.sim
    ref = load_deepmimic(a.clip, fps=30, rest=dyn.character.rest_joints)
    if a.frames:
        ref = ref.slice(0, a.frames)
    T = ref.num_frames
    rs = dyn.reference_states(ref)
    fwd = motion_states(ref.poses, ref.trans, ref.fps, dyn.character.rest_joints[0])

    # (1) velocities vs mj_differentiatePos
    m = sim.model
    errs = []
    for t in range(T - 1):
        q0, _ = sim.map.to_mujoco(fwd[t])
        q1, _ = sim.map.to_mujoco(fwd[t + 1])
        v = np.zeros(m.nv)
        mujoco.mj_differentiatePos(m, v, 1.0 / ref.fps, q0, q1)
        _, qv = sim.map.to_mujoco(fwd[t])
        errs.append(np.abs(v - qv).max())
    print(f"(1) max |qvel(state) - mj_differentiatePos| over frames: {max(errs):.2e}")
    print(
        f"    ref root speed frame0 {np.linalg.norm(rs[0, Q_DIM : Q_DIM + 3]):.3f} m/s, mean fwd speed "
        f"{np.linalg.norm(rs[-1, :2] - rs[0, :2]) / ((T - 1) / ref.fps):.3f} m/s"
    )

    # (2) ground
    lows = foot_min_z(sim, rs)
    feat = dyn.features(rs)
    print(
        f"(2) ankle-box lowest z: min over clip {lows.min() * 1000:.1f} mm, frame0 L/R "
        f"{lows[0, 0] * 1000:.1f}/{lows[0, 1] * 1000:.1f} mm, per-frame min-of-feet median "
        f"{np.median(lows.min(1)) * 1000:.1f} mm; foot joints z frame0 {feat.joints[0, [L_FOOT, R_FOOT], 2]}"
    )
    print(f"    grounding offset (lowest foot point over the clip): {dyn.ground_offset(rs) * 1000:.1f} mm")
    print(f"    standing_height {dyn.character.standing_height:.3f}, ref pelvis z frame0 {rs[0, 2]:.3f}")

    # (3) open loop PD
    for lag in (0, 1):
        s = rs[:1].copy()
        for t in range(1, T):
            tgt = rs[min(T - 1, t + lag - 0), 6:Q_DIM] if lag == 0 else rs[min(T - 1, t + 1), 6:Q_DIM]
            r = dyn.rollout(s, tgt[None, None])
            if r.invalid[0]:
                print("    invalid at", t)
                break
            s = r.states
            f = r.features
            if f.joints[0, 0, 2] < 0.6 * feat.joints[t, 0, 2]:
                break
        print(
            f"(3) PD targets ref[t{'+1' if lag else ''}]: reached frame {t}/{T - 1}: root x,y sim "
            f"{f.joints[0, 0, :2]} ref {feat.joints[t, 0, :2]}; Lfoot sim {f.joints[0, L_FOOT, :2]} ref "
            f"{feat.joints[t, L_FOOT, :2]}"
        )

    # (4) one frame from the reference state with the reference target
    from mocon.control.losses import loss_terms
    from mocon.control.tracker import TrackSettings

    w = TrackSettings.from_config().weights
    tot = {}
    for t in range(1, T):
        r = dyn.rollout(rs[t - 1 : t], rs[t, 6:Q_DIM][None, None])
        terms = loss_terms(r.features, feat[t : t + 1])
        for k, v in terms.items():
            tot.setdefault(k, []).append(w[k] * float(v[0]))
    print(
        "(4) one-frame-from-ref weighted terms (mean over frames): "
        + " ".join(f"{k}={np.mean(v):.3f}" for k, v in tot.items())
    )
    # (5) PD lag with the root held on the reference in the air (targets q~_t, and with the lead)
    from mocon.body.skeleton import MOVABLE_JOINTS
    from mocon.control.losses import rotation_distance_sq
    from mocon.control.tracker import lead_targets

    air = rs.copy()
    air[:, 2] += 1.0
    names = [j.name for j in MOVABLE_JOINTS]
    for lead in (0.0, 0.1):
        tg = lead_targets(air, lead)
        s = air[:1].copy()
        errs = []
        for t in range(1, T):
            s[0, :6], s[0, Q_DIM : Q_DIM + 6] = air[t - 1, :6], air[t - 1, Q_DIM : Q_DIM + 6]
            s = dyn.rollout(s, tg[t][None, None]).states.copy()
            d = rotation_distance_sq(s[0, 6:Q_DIM].reshape(17, 3), air[t, 6:Q_DIM].reshape(17, 3))
            errs.append(np.sqrt(d))
        e = np.array(errs)
        print(
            f"(5) in-air PD lag, target_lead {lead}: "
            + " ".join(f"{names[i]}={e[:, i].mean():.2f}/{e[:, i].max():.2f}" for i in (0, 1, 2))
            + " rad (mean/max)"
        )

    # (6) reference CoM vs the stance foot (lateral), right single support
    off = dyn.ground_offset(rs)
    g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "right_ankle")
    d = mujoco.MjData(m)
    gaps = []
    for t in range(3, min(T, 18)):
        qpos, _ = sim.map.to_mujoco(rs[t])
        qpos[2] -= off
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        c = np.array([[a, b, z] for a in (-1, 1) for b in (-1, 1) for z in (-1, 1)]) * m.geom_size[g]
        p = d.geom_xpos[g] + c @ d.geom_xmat[g].reshape(3, 3).T
        gaps.append(feat.com[t, 1] - p[:, 1].max())
    print(
        f"(6) frames 3-17 (left swing): reference CoM y minus the stance (right) foot's inner edge y: "
        f"{np.min(gaps) * 1000:.0f}..{np.max(gaps) * 1000:.0f} mm (> 0: CoM outside the support)"
    )
    dyn.close()


if __name__ == "__main__":
    main()
