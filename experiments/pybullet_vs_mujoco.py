"""Why PyBullet buckles where MuJoCo stands: both backends under the same ``stand`` controller
(tests/conftest.py), same start state, frame by frame (30 Hz).

Prints per frame: root height of both backends, the joint with the largest angle error from the rest
pose (and the error), PyBullet's PD torque on the knees/ankles/hips against MuJoCo's actuator force,
and the total vertical contact force. Variants (``--variant``) switch single PyBullet settings so that
the cause can be isolated::

    python experiments/pybullet_vs_mujoco.py --seconds 3 --variant base nodamp novel
    python experiments/pybullet_vs_mujoco.py --joints --seconds 1.6
    python experiments/pybullet_vs_mujoco.py --mpjpe OUT_MUJOCO OUT_PYBULLET   # after `mocon track`
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from conftest import stand  # noqa: E402
from mocon.body import load_body_model  # noqa: E402
from mocon.body.skeleton import MOVABLE_JOINTS  # noqa: E402
from mocon.character import build_character  # noqa: E402
from mocon.sim import Simulator  # noqa: E402
from mocon.sim.pybullet_backend import PyBulletSimulator  # noqa: E402

NAMES = [j.name for j in MOVABLE_JOINTS]


def variant(sim: PyBulletSimulator, name: str) -> None:
    """Apply one PyBullet setting change to the in-process world."""
    import pybullet as p

    w = sim.world
    links = range(-1, p.getNumJoints(w.body, physicsClientId=w.cid))
    if name in ("nodamp", "all"):
        for j in links:
            p.changeDynamics(w.body, j, linearDamping=0.0, angularDamping=0.0, physicsClientId=w.cid)
    if name in ("jointdamp0",):
        for j in links:
            p.changeDynamics(w.body, j, jointDamping=0.0, physicsClientId=w.cid)
    if name in ("novel", "all"):
        for j in links:
            p.changeDynamics(w.body, j, maxJointVelocity=1e4, physicsClientId=w.cid)
    if name == "substep1":
        p.setPhysicsEngineParameter(numSubSteps=1, physicsClientId=w.cid)
    if name == "iters50":
        p.setPhysicsEngineParameter(numSolverIterations=50, physicsClientId=w.cid)
    w.clean = p.saveState(physicsClientId=w.cid)


class Recorder:
    """Wraps BulletWorld.pd_torques / step to keep the last frame's torques and contact forces."""

    def __init__(self, world):
        import pybullet as p

        self.p, self.w = p, world
        self.tau: list[np.ndarray] = []
        self.fz: list[float] = []
        orig_pd, orig_step = world.pd_torques, world.step

        def pd(target):
            t = orig_pd(target)
            self.tau.append(t.copy())
            return t

        def step(target):
            out = orig_step(target)
            cps = p.getContactPoints(bodyA=world.body, physicsClientId=world.cid)
            self.fz.append(sum(cp[9] for cp in cps))
            return out

        world.pd_torques, world.step = pd, step


def mujoco_forces(mj: Simulator, state: np.ndarray, target: np.ndarray):
    """Serial MuJoCo frame from ``state``: actuator forces (51,) averaged, vertical contact force."""
    m = mj.model
    d = mujoco.MjData(m)
    qpos, qvel = mj.map.to_mujoco(state)
    d.qpos[:], d.qvel[:] = qpos, qvel
    d.ctrl[:] = target
    mujoco.mj_forward(m, d)
    acts, fz = [], []
    for _ in range(8):
        mujoco.mj_step(m, d)
        acts.append(d.actuator_force.copy())
        f6 = np.zeros(6)
        tot = 0.0
        for i in range(d.ncon):
            mujoco.mj_contactForce(m, d, i, f6)
            tot += f6[0] * abs(d.contact[i].frame[2])
        fz.append(tot)
    return np.mean(acts, 0), float(np.mean(fz))


def trace(char, seconds: float, name: str) -> None:
    with Simulator(char) as mj, PyBulletSimulator(char) as pb:
        if name != "base":
            variant(pb, name)
        rec = Recorder(pb.world)
        t0 = time.perf_counter()
        h_pb = stand(pb, seconds)
        t_pb = time.perf_counter() - t0
        t0 = time.perf_counter()
        h_mj = stand(mj, seconds)
        t_mj = time.perf_counter() - t0
        print(
            f"[{name}] min height / standing: pybullet {h_pb.min() / char.standing_height:.3f} "
            f"mujoco {h_mj.min() / char.standing_height:.3f}  ({t_pb:.1f} s / {t_mj:.1f} s)"
        )
        low = h_pb < 0.9 * char.standing_height
        first = int(np.argmax(low)) if low.any() else -1
        print(f"  pybullet below 0.9 at frame {first} ({first / 30:.2f} s)")
        tau = np.array(rec.tau).reshape(-1, 17, 3)
        fz = np.array(rec.fz)
        steps = len(fz)
        for f in range(0, len(h_pb), 6):
            sl = slice(f * 8, min(f * 8 + 8, steps))
            t = tau[9 + f * 9 : 9 + f * 9 + 8] if False else tau[sl]
            ki = NAMES.index("left_knee")
            print(
                f"  t={f / 30:4.2f} h_pb={h_pb[f]:.3f} h_mj={h_mj[f]:.3f} "
                f"Fz_pb={fz[sl].mean():7.1f} tau_pb(lknee)={np.round(t[:, ki].mean(0), 1)}"
            )


def compare_joints(char, seconds: float) -> None:
    """Same controller, per-frame joint-angle errors from rest and torques, both backends."""
    with Simulator(char) as mj, PyBulletSimulator(char) as pb:
        rec = Recorder(pb.world)
        ankles = [3 * NAMES.index(n) for n in ("left_ankle", "right_ankle")]
        out = {}
        for sim in (mj, pb):
            s = sim.standing_state()
            s[57 + 6 :] += np.random.default_rng(0).normal(scale=0.3, size=51)
            fb = sim.frame(s, np.zeros((1, 51)))
            rows = []
            for _ in range(int(seconds * 30)):
                com, cv = fb.com[0, 0], fb.com_vel[0, 0]
                sup = fb.joints[0, 0][[7, 8, 10, 11]].mean(axis=0)
                h = max(com[2] - sup[2], 0.1)
                target = np.zeros(51)
                target[ankles] = 2.0 * (sup[1] - com[1]) / h - 0.3 * cv[1] / h
                st = fb.state[0, 0]
                if sim is mj:
                    act, fz = mujoco_forces(mj, st, target)
                else:
                    n0 = len(rec.tau)
                fb = sim.frame(st, target[None])
                if sim is pb:
                    act = np.array(rec.tau[n0 + 1 :]).reshape(-1, 51).mean(0)  # skip the probe
                    fz = float(np.mean(rec.fz[-8:]))
                rot = fb.state[0, 0, 6:57]
                rows.append((fb.state[0, 0, 2], rot - target, act, fz, target))
            out[sim.name if hasattr(sim, "name") else "mujoco"] = rows
        mjr, pbr = out.get("mujoco", out.get(None)), out["pybullet"]
        keys = [k for k in out if k != "pybullet"]
        mjr = out[keys[0]]
        for f in range(0, len(pbr), 3):
            hm, em, am, fm, _ = mjr[f]
            hp, ep, ap, fp, _ = pbr[f]
            em3, ep3 = em.reshape(17, 3), ep.reshape(17, 3)
            jm = np.argmax(np.linalg.norm(ep3, axis=1))
            print(
                f"t={(f + 1) / 30:4.2f} h mj {hm:.3f} pb {hp:.3f} | Fz mj {fm:6.1f} pb {fp:6.1f} | "
                "worst pb joint "
                f"{NAMES[jm]:>11s} err pb {np.round(ep3[jm], 3)} mj {np.round(em3[jm], 3)} | "
                f"tau pb {np.round(ap.reshape(17, 3)[jm], 1)} mj {np.round(am.reshape(17, 3)[jm], 1)}"
            )


def score(dirs: list[str]) -> None:
    """MPJPE (mm, root-relative, mocon.eval.metrics) of ``mocon track walk ... -o DIR`` outputs
    against the tracker's own (grounded) reference, over the frames each best trial reached."""
    import json

    from mocon.control.dynamics import SimDynamics
    from mocon.control.samplers import make_sampler
    from mocon.control.tracker import Tracker
    from mocon.eval import metrics
    from mocon.formats.deepmimic import load_deepmimic

    body = load_body_model("free")
    dyn = SimDynamics.create(body, nthread=1)
    try:
        tr = Tracker(dyn, make_sampler("uniform"))
        for d in dirs:
            summ = json.loads(Path(d, "summary.json").read_text())
            tr.setup(load_deepmimic(summ["reference"], fps=30.0, body=body), None)
            trials = Path(d, "checkpoint").glob("trial_*.npz")
            best = max(trials, key=lambda f: int(np.load(f)["frames_done"]))
            z = np.load(best)
            f = int(z["frames_done"])
            sim_j = dyn.features(z["states"][:f]).joints
            mp = metrics.mpjpe(sim_j, tr.ref_feat.joints[:f])
            print(
                f"{d}: success {sum(summ['success'])}/{len(summ['success'])} frames {summ['frames_done']}"
                f"/{summ['frames']} restarts {summ['restarts']} mpjpe {mp:.1f} mm "
                f"({summ['seconds_this_run']:.0f} s)"
            )
    finally:
        dyn.close()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--variant", nargs="*", default=["base"])
    ap.add_argument("--joints", action="store_true", help="per-joint error / torque comparison")
    ap.add_argument("--mpjpe", nargs="*", default=None, help="score `mocon track -o DIR` outputs")
    a = ap.parse_args()
    if a.mpjpe:
        score(a.mpjpe)
        return
    char = build_character(load_body_model("free"))
    if a.joints:
        compare_joints(char, a.seconds)
        return
    for v in a.variant:
        trace(char, a.seconds, v)


if __name__ == "__main__":
    main()
