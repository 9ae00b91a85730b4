"""What the tracked stance feet do at the contact, step by step (not part of the tests).

    python experiments/stance_contacts.py [--clip walk] [--seed 0] [-n 1000 -k 20] [--foot left]
    MOCON_CONFIG=overlay.yaml python experiments/stance_contacts.py ...   # a contact or PD variant

Tracks the clip once with the default sampler, then replays the traced path (its start states and its
corrections, ``TrialResult.corrections``, through ``Tracker.pd_targets`` as the tracker simulates them)
by serial ``mj_step`` on a fresh ``MjData`` per frame, and prints for each frame in which the reference
plants the foot (``Tracker.planted``): the foot's contact points per 240 Hz step, the normal force in
body weights, the largest tangential / normal ratio, the force-weighted slip speed of the contact points
(m/s), the chatter (mean ``|w_k - w_k-1|`` of the foot's angular velocity per step, rad/s), the foot
box's world pitch and roll (deg) against the reference's, and the replay's drift from the tracked end
state. The last line sums it up over the planted frames as ``name=value``.
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np

from mocon.body import load_body_model
from mocon.control.dynamics import SimDynamics
from mocon.control.samplers import default_sampler, make_sampler
from mocon.control.tracker import Tracker, TrackSettings
from mocon.formats.deepmimic import load_deepmimic
from mocon.sim.rollout import substep_targets

FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS


def tilt(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> tuple[float, float]:
    """World pitch (the tilt of the box's longest axis) and roll (of its middle axis) of a foot box, deg."""
    rot = data.geom_xmat[geom].reshape(3, 3)
    order = np.argsort(model.geom_size[geom])
    return float(np.degrees(np.arcsin(rot[2, order[2]]))), float(np.degrees(np.arcsin(rot[2, order[1]])))


def replay_frame(sim, state: np.ndarray, ctrl: np.ndarray, foot: int, geom: int, weight: float):
    """Serial steps of one frame from ``state`` under per-step controls ``ctrl`` (S, nu): the per-step
    rows (contacts, N / body weight, max tangential / normal, slip m/s) and angular velocities, and the
    end state and data."""
    m = sim.model
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, sim.full_state(state), FULL)
    rows, omega = [], []
    for step_ctrl in ctrl:
        d.ctrl[:] = step_ctrl
        mujoco.mj_step(m, d)
        n, fn, ratio, slip = 0, 0.0, 0.0, 0.0
        for i in range(d.ncon):
            c = d.contact[i]
            if foot not in (m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]):
                continue
            f = np.zeros(6)
            mujoco.mj_contactForce(m, d, i, f)
            jac = np.zeros((3, m.nv))
            mujoco.mj_jac(m, d, jac, None, c.pos, foot)
            n, fn = n + 1, fn + f[0]
            ratio = max(ratio, float(np.linalg.norm(f[1:3]) / max(f[0], 1e-9)))
            slip += f[0] * float(np.linalg.norm((jac @ d.qvel)[:2]))
        rows.append((n, fn / weight, ratio, slip / fn if fn > 0 else 0.0))
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, foot, vel, 0)
        omega.append(vel[:3].copy())
    end = np.empty(mujoco.mj_stateSize(m, FULL))
    mujoco.mj_getState(m, d, end, FULL)
    return np.array(rows), np.array(omega), end, d


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clip", default="walk")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-n", type=int, default=1000)
    ap.add_argument("-k", type=int, default=20)
    ap.add_argument("--foot", choices=("left", "right"), default="left")
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    dyn = SimDynamics.create(load_body_model("free"), nthread=a.threads)
    try:
        settings = TrackSettings.from_config(num_samples=a.n, num_saved=a.k)
        tr = Tracker(dyn, make_sampler(default_sampler()), settings)
        tr.setup(load_deepmimic(a.clip, fps=30, body=dyn.body), None)
        res = tr.run_trial(a.seed)
    finally:
        dyn.close()
    sim, side = dyn.sim, 0 if a.foot == "left" else 1
    m = sim.model
    name = f"{a.foot}_ankle"
    foot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
    geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
    weight = float(m.body_mass.sum() * -m.opt.gravity[2])
    print(f"{a.clip} seed {a.seed}: {res.frames_done} frames, success {res.success}; {a.foot} foot, "
          f"frames the reference plants it")  # fmt: skip
    print("frame | contacts per step | N / BW (mean) | max Ft/Fn | slip m/s | chatter rad/s | "
          "pitch / roll deg (reference) | replay drift")  # fmt: skip
    summary = []
    ref_data = mujoco.MjData(m)
    for t in range(1, res.frames_done):
        if not tr.planted[t, side]:
            continue
        target, start = tr.pd_targets(res.states[t - 1][None], res.corrections[t][None, None], t,
                                      res.corrections[t - 1][None])  # fmt: skip
        ctrl = substep_targets(target, start, sim.substeps)[0, 0]
        rows, omega, end, d = replay_frame(sim, res.states[t - 1], ctrl, foot, geom, weight)
        drift = float(np.abs(sim.map.from_mujoco(end[1 : 1 + m.nq], end[1 + m.nq : 1 + m.nq + m.nv])
                             - res.states[t]).max())  # fmt: skip
        chatter = float(np.abs(np.diff(omega, axis=0)).sum(axis=1).mean())
        pitch, roll = tilt(m, d, geom)
        qpos, qvel = sim.map.to_mujoco(tr.ref_states[t])
        ref_data.qpos[:], ref_data.qvel[:] = qpos, qvel
        mujoco.mj_kinematics(m, ref_data)
        rp, rr = tilt(m, ref_data, geom)
        slip = float(rows[:, 3][rows[:, 0] > 0].mean()) if (rows[:, 0] > 0).any() else 0.0
        airborne = float((rows[:, 0] == 0).mean())
        summary.append((rows[:, 0].mean(), slip, chatter, abs(pitch - rp), abs(roll - rr), airborne))
        print(f"{t} | {' '.join(str(int(c)) for c in rows[:, 0])} | {rows[:, 1].mean():.2f} | "
              f"{rows[:, 2].max():.2f} | {slip:.2f} | {chatter:.2f} | {pitch:5.1f} / {roll:5.1f} "
              f"({rp:5.1f} / {rr:5.1f}) | {drift:.1e}")  # fmt: skip
    s = np.array(summary) if summary else np.zeros((1, 6))
    print(f"planted_frames={len(summary)} contacts={s[:, 0].mean():.2f} slip={s[:, 1].mean():.3f} "
          f"chatter={s[:, 2].mean():.2f} pitch_err={s[:, 3].mean():.2f} roll_err={s[:, 4].mean():.2f} "
          f"airborne_steps={s[:, 5].mean():.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
