"""Batched simulation of one 30 Hz frame for many candidate targets (MuJoCo ``rollout``).

For K start states and N target poses per state (51-D axis-angle joint targets), every candidate is
simulated for one sampling frame: ``substeps`` (8) MuJoCo steps at 240 Hz with the targets held in
``ctrl``, so the position actuators recompute the PD torques at every step. All K x N candidates go
through one call of ``mujoco.rollout`` on a persistent thread pool: no Python loop over candidates.

A rollout is bit-identical to serial ``mj_step`` from the same full-physics state when the same
``qacc_warmstart`` is given (``initial_warmstart``; default zeros, what :meth:`Simulator.serial_frame`
uses too). The rollout does not return the end warmstart, so a frame always starts from the given one.

After the rollout, what the sampling losses need is computed for the end states by vectorised forward
kinematics in numpy (:class:`Kinematics`; equal to MuJoCo's ``mj_kinematics``/``mj_comPos`` to
rounding): the 24 SMPL joints' world positions and linear velocities, the centre of mass and its
velocity, the end effectors (skeleton.END_EFFECTORS: feet, hands, head). Foot contact comes from
the touch sensors around the feet: a foot is in contact when its sensor read a force in any of the
frame's substeps (MuJoCo computes sensors at the start of each step, so this covers the states from
the frame's start to one substep before its end).

A candidate is *invalid* when during the frame any state value is not finite, a root or joint speed
exceeds ``config/character.yaml`` ``mujoco.max_root_speed`` / ``max_joint_speed``, or MuJoCo reset the
simulation (its reaction to a diverging step: the time then does not advance to ``substeps * dt``).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout
from scipy.spatial.transform import Rotation

from mocon.body.skeleton import END_EFFECTORS, FEET, JOINT_NAMES, NUM_JOINTS
from mocon.errors import MoconError
from mocon.sim.mjcf import character_mjcf
from mocon.sim.state import Q_DIM, STATE_DIM, StateMap, quat_to_matrix

_FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
_log = logging.getLogger(__name__)


def _log_mujoco_warning(message: str) -> None:
    """MuJoCo's warnings (a diverging candidate: "Nan, Inf or huge value in QACC ...") go to the debug
    log, not the terminal: such a candidate is flagged invalid (module docstring) and the tracker
    redraws it, so the message is no news to a user."""
    _log.debug("MuJoCo: %s", message)


@dataclass(frozen=True)
class FrameBatch:
    """The end of one simulated frame for K start states x N candidates (all arrays lead with K, N)."""

    state: np.ndarray  # (K, N, 114) end states (q, qdot), see mocon.sim.state
    joints: np.ndarray  # (K, N, 24, 3) world positions of the 24 SMPL joints
    joint_vel: np.ndarray  # (K, N, 24, 3) their world linear velocities
    com: np.ndarray  # (K, N, 3) centre of mass, world
    com_vel: np.ndarray  # (K, N, 3) its velocity
    ang_mom: np.ndarray  # (K, N, 3) centroidal angular momentum per unit mass (m^2/s), Kinematics
    end_effectors: np.ndarray  # (K, N, 5, 3) = joints[..., END_EFFECTORS, :]
    foot_contact: np.ndarray  # (K, N, 2) bool, left / right foot touched the terrain during the frame
    valid: np.ndarray  # (K, N) bool, False: the candidate blew up (see module docstring)
    qpos: np.ndarray  # (K, N, nq) MuJoCo end configuration
    qvel: np.ndarray  # (K, N, nv) MuJoCo end velocity

    @property
    def shape(self) -> tuple[int, int]:
        return self.valid.shape  # type: ignore[return-value]


class Kinematics:
    """Vectorised forward kinematics of a character model: positions, velocities, centre of mass."""

    def __init__(self, model: mujoco.MjModel, body_names: tuple[str, ...] | None = None):
        root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, JOINT_NAMES[0])
        if root < 0:
            raise MoconError("model has no body 'pelvis': not a mocon character")
        bodies = [b for b in range(model.nbody) if model.body_rootid[b] == root]
        self.bodies = bodies
        self.parent = {b: int(model.body_parentid[b]) for b in bodies}
        self.pos = {b: model.body_pos[b].copy() for b in bodies}
        self.rot = {b: quat_to_matrix(model.body_quat[b]) for b in bodies}
        self.ipos = {b: model.body_ipos[b].copy() for b in bodies}
        self.mass = np.array([model.body_mass[b] for b in bodies])
        # each body's rotational inertia about its centre of mass, in the body frame: (B, 3, 3)
        iq = [quat_to_matrix(model.body_iquat[b]) for b in bodies]
        self.inertia = np.stack([r @ np.diag(model.body_inertia[b]) @ r.T
                                 for r, b in zip(iq, bodies, strict=True)])  # fmt: skip
        self.jtype: dict[int, int] = {}
        self.qadr: dict[int, int] = {}
        self.vadr: dict[int, int] = {}
        for b in bodies:
            n = int(model.body_jntnum[b])
            if n == 0:
                continue
            if n != 1:
                raise MoconError("character bodies have at most one joint")
            j = int(model.body_jntadr[b])
            self.jtype[b] = int(model.jnt_type[j])
            self.qadr[b] = int(model.jnt_qposadr[j])
            self.vadr[b] = int(model.jnt_dofadr[j])
        if self.jtype.get(root) != mujoco.mjtJoint.mjJNT_FREE:
            raise MoconError("the pelvis must carry the free root joint")
        self.root = root
        sites = []
        for name in JOINT_NAMES:
            s = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
            if s < 0:
                raise MoconError(f"model has no site {name!r} at the SMPL joint")
            sites.append(s)
        self.site_body = [int(model.site_bodyid[s]) for s in sites]
        self.site_pos = np.array([model.site_pos[s] for s in sites])

    def __call__(self, qpos: np.ndarray, qvel: np.ndarray) -> dict[str, np.ndarray]:
        """qpos (M, nq), qvel (M, nv) -> joints, joint_vel (M, 24, 3), com, com_vel, ang_mom (M, 3).

        ``ang_mom`` is the centroidal angular momentum per unit mass (m^2/s), about the centre of mass c:
        ``L / M = (sum_i m_i x_i x v_i + R_i I_i R_i^T w_i) / M - c x cdot`` over the bodies i (centre of
        mass x_i, velocity v_i, inertia I_i in the body frame R_i, angular velocity w_i); MuJoCo's
        ``subtree_angmom`` of the pelvis divided by the mass."""
        m = qpos.shape[0]
        xr: dict[int, np.ndarray] = {}
        xp: dict[int, np.ndarray] = {}
        w: dict[int, np.ndarray] = {}
        v: dict[int, np.ndarray] = {}
        com = np.zeros((m, 3))
        com_vel = np.zeros((m, 3))
        nb = len(self.bodies)
        x_all, v_all = np.empty((m, nb, 3)), np.empty((m, nb, 3))
        for i, b in enumerate(self.bodies):
            jt = self.jtype.get(b)
            if b == self.root:
                a, d = self.qadr[b], self.vadr[b]
                xp[b] = qpos[:, a : a + 3]
                xr[b] = quat_to_matrix(qpos[:, a + 3 : a + 7])
                v[b] = qvel[:, d : d + 3]
                w[b] = np.einsum("mij,mj->mi", xr[b], qvel[:, d + 3 : d + 6])
            else:
                p = self.parent[b]
                xp[b] = xp[p] + xr[p] @ self.pos[b]
                r = xr[p] @ self.rot[b]
                w_b = w[p]
                if jt == mujoco.mjtJoint.mjJNT_BALL:
                    a, d = self.qadr[b], self.vadr[b]
                    r = r @ quat_to_matrix(qpos[:, a : a + 4])
                    w_b = w_b + np.einsum("mij,mj->mi", r, qvel[:, d : d + 3])
                elif jt is not None:
                    raise MoconError("character joints must be ball joints")
                xr[b] = r
                w[b] = w_b
                v[b] = v[p] + np.cross(w[p], xp[b] - xp[p])
            off = xr[b] @ self.ipos[b]
            x_all[:, i], v_all[:, i] = xp[b] + off, v[b] + np.cross(w[b], off)
            com += self.mass[i] * x_all[:, i]
            com_vel += self.mass[i] * v_all[:, i]
        total = self.mass.sum()
        com, com_vel = com / total, com_vel / total
        rot = np.stack([xr[b] for b in self.bodies], axis=1)  # (M, B, 3, 3)
        spin = np.einsum("bij,mbkj,mbk->mbi", self.inertia, rot, np.stack([w[b] for b in self.bodies], 1))
        ang = np.einsum("b,mbi->mi", self.mass, np.cross(x_all, v_all)) + np.einsum("mbij,mbj->mi", rot, spin)
        joints = np.empty((m, NUM_JOINTS, 3))
        joint_vel = np.empty((m, NUM_JOINTS, 3))
        for k, (b, sp) in enumerate(zip(self.site_body, self.site_pos, strict=True)):
            off = xr[b] @ sp
            joints[:, k] = xp[b] + off
            joint_vel[:, k] = v[b] + np.cross(w[b], off)
        ang_mom = ang / total - np.cross(com, com_vel)  # about the centre of mass
        return {"joints": joints, "joint_vel": joint_vel, "com": com, "com_vel": com_vel, "ang_mom": ang_mom}


def frame_args(states: Any, targets: Any, nu: int) -> tuple[np.ndarray, np.ndarray]:
    """Start states as (K, 114) and targets as (K, N, nu) (an (N, nu) array is shared by every state)."""
    s = np.atleast_2d(np.asarray(states, dtype=np.float64))
    if s.ndim != 2 or s.shape[1] != STATE_DIM:
        raise MoconError(f"start states must be (K, {STATE_DIM}), got {np.shape(states)}")
    k = s.shape[0]
    t = np.asarray(targets, dtype=np.float64)
    if t.ndim == 2:
        t = np.broadcast_to(t, (k,) + t.shape)
    if t.ndim != 3 or t.shape[0] != k or t.shape[2] != nu:
        raise MoconError(f"targets must be (K={k}, N, {nu}), got {np.shape(targets)}")
    return s, t


PD_ERRORS = ("rotvec", "geodesic")  # config/character.yaml mujoco.pd_error


def geodesic_ctrl(ctrl: np.ndarray, start_pose: np.ndarray) -> np.ndarray:
    """Ball-joint controls (..., S, 51) whose PD error at the frame's start is the local rotation error.

    MuJoCo's position actuator on a ball joint acts on the joint's rotation vector ``theta = log(q)``,
    ``tau = Kp (c - theta) - Kd w`` per axis. The PD meant for a target ``q_bar`` (the paper's PyBullet
    spherical joints) is ``tau = Kp log(q^-1 q_bar) - Kd w``, the rotation from the joint to its target in
    the joint's own (child) frame, where ``w`` lives too. With ``c = log(q_bar)`` the two differ by the
    inverse right Jacobian of ``log`` at ``theta``, ``log(q exp(d)) ~ theta + J_r^-1(theta) d`` with
    ``J_r^-1 = I + [theta]x / 2 + ...``: for ``|theta|`` of 1-1.7 rad (arms hanging from the T-pose rest,
    bent elbows and knees) the torque points 25-50 deg away from the error (the tracked run's shoulders),
    a non-conservative stiffness. Here

        c_s = theta_0 + log(R(theta_0)^T R(theta_bar_s)),

    ``theta_0`` the joint's pose at the frame's start (``start_pose``, (..., 51)), for every control step
    ``s``: the torque is the geodesic one at the start of the frame and off only by the distortion of the
    frame's own motion ``theta(t) - theta_0`` after it.
    """
    c = np.asarray(ctrl, dtype=np.float64)
    lead = c.shape[:-1]
    theta0 = np.broadcast_to(np.asarray(start_pose, dtype=np.float64)[..., None, :], c.shape).reshape(-1, 3)
    theta0 = np.array(theta0)  # scipy needs a writable array
    local = (Rotation.from_rotvec(theta0).inv() * Rotation.from_rotvec(c.reshape(-1, 3))).as_rotvec()
    return (theta0 + local).reshape(lead + (c.shape[-1],))


def substep_targets(targets: np.ndarray, start_targets: np.ndarray | None, substeps: int) -> np.ndarray:
    """The PD target of every control step of a frame, (K, N, substeps, nu), from the frame's targets
    (K, N, nu): held for the whole frame (``start_targets`` None, the paper's piecewise-constant
    target), or ramped linearly from the target in force at the frame's start (K, nu), one per start
    state, ``q_bar_i = a + (i / S) (q_bar - a)`` at step ``i = 1..S``, so that the target is continuous
    from frame to frame and reaches this frame's at its end."""
    t = np.asarray(targets, dtype=np.float64)
    k, _, nu = t.shape
    if start_targets is None:
        return np.repeat(t[:, :, None], substeps, axis=2)
    a = np.asarray(start_targets, dtype=np.float64)
    if a.shape != (k, nu):
        raise MoconError(f"start targets must be (K={k}, {nu}), got {a.shape}")
    w = (np.arange(1, substeps + 1) / substeps)[None, None, :, None]
    return a[:, None, None] + w * (t[:, :, None] - a[:, None, None])


def frame_batch(
    state: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, kin: dict[str, np.ndarray],
    contact: np.ndarray, valid: np.ndarray, k: int, n: int,
) -> FrameBatch:  # fmt: skip
    """A :class:`FrameBatch` of K*N flat end-of-frame arrays (state-major), reshaped to (K, N, ...)."""

    def kn(x: np.ndarray) -> np.ndarray:
        return x.reshape((k, n) + x.shape[1:])

    joints = kn(kin["joints"])
    return FrameBatch(
        state=kn(state),
        joints=joints,
        joint_vel=kn(kin["joint_vel"]),
        com=kn(kin["com"]),
        com_vel=kn(kin["com_vel"]),
        ang_mom=kn(kin["ang_mom"]),
        end_effectors=joints[:, :, list(END_EFFECTORS)],
        foot_contact=kn(contact),
        valid=kn(valid),
        qpos=kn(qpos),
        qvel=kn(qvel),
    )


def compile_model(character: Any, terrain: Any = None) -> mujoco.MjModel:
    """The MuJoCo model of ``character`` (mocon.character.Character) on ``terrain``."""
    xml = character_mjcf(character, terrain)
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise MoconError(f"MuJoCo rejected the character model: {exc}") from None


class Simulator:
    """A character on a terrain in MuJoCo, with a persistent rollout thread pool.

    Use as a context manager (or call :meth:`close`) to stop the pool's threads.
    """

    def __init__(self, character: Any, terrain: Any = None, *, nthread: int = 1, model: Any = None):
        self.character = character
        if mujoco.get_mju_user_warning() is None:  # keep a handler the caller installed
            mujoco.set_mju_user_warning(_log_mujoco_warning)
        self.model: mujoco.MjModel = compile_model(character, terrain) if model is None else model
        conf = character.config
        self.substeps = int(conf["properties"]["substeps"])
        self.dt = float(self.model.opt.timestep)
        mj = conf["mujoco"]
        self.max_root_speed = float(mj["max_root_speed"])
        self.max_joint_speed = float(mj["max_joint_speed"])
        self.pd_error = str(mj["pd_error"])
        if self.pd_error not in PD_ERRORS:
            raise MoconError(f"character.yaml mujoco.pd_error must be one of {', '.join(PD_ERRORS)}, "
                             f"got {self.pd_error!r}")  # fmt: skip
        self.touch_threshold = float(mj["touch_threshold"])
        self.map = StateMap(self.model)
        self.kin = Kinematics(self.model)
        self.nthread = max(0, int(nthread))
        self._datas = [mujoco.MjData(self.model) for _ in range(max(1, self.nthread))]
        pool_threads = self.nthread if self.nthread > 1 else 0  # 0 or 1: run on the calling thread
        self._pool: mj_rollout.Rollout | None = mj_rollout.Rollout(nthread=pool_threads)
        self.nstate = mujoco.mj_stateSize(self.model, _FULL)
        self._template = np.empty(self.nstate)
        mujoco.mj_getState(self.model, self._datas[0], self._template, _FULL)
        touch_ids = [
            mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SENSOR, f"{JOINT_NAMES[f]}_touch") for f in FEET
        ]
        self._touch = np.array([int(self.model.sensor_adr[i]) for i in touch_ids])
        self._buf: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    # -- lifecycle
    def close(self) -> None:
        if self._pool is not None:
            self._pool.close()
            self._pool = None

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- states
    def standing_state(self) -> np.ndarray:
        """(114,) the rest pose standing on z = 0 at the origin, at rest (``qpos0``)."""
        return self.map.from_mujoco(self.model.qpos0, np.zeros(self.model.nv))

    def full_state(self, states: np.ndarray, time: float = 0.0) -> np.ndarray:
        """(..., 114) -> (..., nstate) MuJoCo full-physics states (time, qpos, qvel)."""
        s = np.asarray(states, dtype=np.float64)
        qpos, qvel = self.map.to_mujoco(s)
        out = np.broadcast_to(self._template, s.shape[:-1] + (self.nstate,)).copy()
        out[..., 0] = time
        out[..., 1 : 1 + self.model.nq] = qpos
        out[..., 1 + self.model.nq : 1 + self.model.nq + self.model.nv] = qvel
        return out

    # -- simulation
    def frame(
        self,
        states: np.ndarray,
        targets: np.ndarray,
        *,
        warmstart: np.ndarray | None = None,
        chunk_size: int | None = None,
        start_targets: np.ndarray | None = None,
    ) -> FrameBatch:
        """Simulate one sampling frame for every (start state, target) pair.

        Args:
            states: (K, 114) start states (or (114,) for K = 1).
            targets: (K, N, 51) axis-angle joint targets, or (N, 51) shared by every start state.
            warmstart: (K, nv) MuJoCo ``qacc_warmstart`` per start state (default zeros).
            start_targets: (K, 51) targets in force when the frame starts: the target ramps from
                them to ``targets`` over the frame (:func:`substep_targets`); None holds ``targets``.
        """
        s, t = frame_args(states, targets, self.model.nu)
        k = s.shape[0]
        n = t.shape[1]
        b = k * n
        init = np.repeat(self.full_state(s), n, axis=0)
        ctrl = substep_targets(t, start_targets, self.substeps).reshape(b, self.substeps, self.model.nu)
        ctrl = np.ascontiguousarray(self._pd_ctrl(ctrl, np.repeat(s[:, 6:Q_DIM], n, axis=0)))
        ws = (
            np.zeros((b, self.model.nv))
            if warmstart is None
            else np.repeat(np.asarray(warmstart, dtype=np.float64).reshape(k, self.model.nv), n, axis=0)
        )
        state_out, sensor_out = self._buffers(b)
        if self._pool is None:
            raise MoconError("simulator is closed")
        self._pool.rollout(
            self.model,
            self._datas,
            init,
            ctrl,
            initial_warmstart=ws,
            state=state_out,
            sensordata=sensor_out,
            nstep=self.substeps,
            chunk_size=chunk_size,
        )
        return self._frame_batch(state_out, sensor_out, k, n)

    def _pd_ctrl(self, ctrl: np.ndarray, start_pose: np.ndarray) -> np.ndarray:
        """The actuators' controls (..., S, nu) for PD targets ``ctrl`` from joint poses ``start_pose``
        (..., 51) at the frame's start, per ``mujoco.pd_error`` (:func:`geodesic_ctrl`)."""
        return geodesic_ctrl(ctrl, start_pose) if self.pd_error == "geodesic" else ctrl

    def _buffers(self, b: int) -> tuple[np.ndarray, np.ndarray]:
        if b not in self._buf:
            self._buf.clear()
            self._buf[b] = (
                np.empty((b, self.substeps, self.nstate)),
                np.empty((b, self.substeps, self.model.nsensordata)),
            )
        st, se = self._buf[b]
        return st, se

    def _frame_batch(self, traj: np.ndarray, sensors: np.ndarray, k: int, n: int) -> FrameBatch:
        nq, nv = self.model.nq, self.model.nv
        end = traj[:, -1]
        qpos = end[:, 1 : 1 + nq].copy()
        qvel = end[:, 1 + nq : 1 + nq + nv].copy()
        vel = traj[:, :, 1 + nq : 1 + nq + nv]
        finite = np.isfinite(traj).all(axis=(1, 2))
        with np.errstate(invalid="ignore"):
            root_speed = np.abs(vel[:, :, 0:3]).max(axis=(1, 2))
            joint_speed = np.abs(vel[:, :, 3:]).max(axis=(1, 2))
        time_ok = np.abs(traj[:, -1, 0] - self.substeps * self.dt) < 0.5 * self.dt
        valid = finite & time_ok & (root_speed <= self.max_root_speed) & (joint_speed <= self.max_joint_speed)
        # Invalid candidates get a finite placeholder end state (the start-free qpos0 at rest) so
        # downstream maths never sees NaN; they must be discarded by ``valid``.
        if not valid.all():
            qpos[~valid] = self.model.qpos0
            qvel[~valid] = 0.0
        kin = self.kin(qpos, qvel)
        touch = sensors[:, :, self._touch]
        contact = np.nan_to_num(touch, nan=0.0).max(axis=1) > self.touch_threshold
        state = self.map.from_mujoco(qpos, qvel)
        return frame_batch(state, qpos, qvel, kin, contact, valid, k, n)

    def serial_frame(self, state: np.ndarray, target: np.ndarray, warmstart: np.ndarray | None = None):
        """Reference: one frame by serial ``mj_step`` on a fresh MjData; returns the (nstate,) end state."""
        d = mujoco.MjData(self.model)
        mujoco.mj_setState(self.model, d, self.full_state(np.asarray(state)), _FULL)
        d.qacc_warmstart[:] = 0.0 if warmstart is None else warmstart
        d.ctrl[:] = self._pd_ctrl(np.asarray(target, dtype=np.float64)[None], np.asarray(state)[6:Q_DIM])[0]
        for _ in range(self.substeps):
            mujoco.mj_step(self.model, d)
        out = np.empty(self.nstate)
        mujoco.mj_getState(self.model, d, out, _FULL)
        return out
