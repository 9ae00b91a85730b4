"""The tracker's view of the simulator: a :class:`mocon.sim.backend.SimBackend` (MuJoCo's
:class:`~mocon.sim.Simulator` or PyBullet's) behind the ``Dynamics`` protocol.

Reference states. The 30 Hz reference becomes 114-D character states (:func:`mocon.sim.motion_states`);
the velocities the losses compare with (L_dyn, L_ban) are central differences
``(q_{t+1} - q_{t-1}) / 2 dt`` (the mean of the forward differences on both sides), which is the
velocity *at* frame ``t``, what a candidate has at the end of its frame; frame 0 (the initial state of
the character, supplement "Sampling details") keeps the forward difference, the last frame the
backward one.

Features of states (reference or simulated) come from the simulator's vectorised forward kinematics,
so reference and candidates are measured on the same character: 24 joint positions and velocities,
centre of mass, its velocity and the centroidal angular momentum; COCO-17 keypoints (for L_reproj
only) from the body model's forward pass of the state's body pose.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mocon.body.skeleton import NUM_ACTUATED_DOF
from mocon.control.losses import Features
from mocon.control.tracker import Rollout
from mocon.errors import MoconError
from mocon.motion import Motion
from mocon.sim import motion_states, state_to_pose, states_to_motion
from mocon.sim.backend import SimBackend, make_simulator
from mocon.sim.state import Q_DIM


def central_velocities(states: np.ndarray) -> np.ndarray:
    """(T, 114) states with forward-difference velocities -> the same with central differences."""
    out = states.copy()
    if states.shape[0] >= 3:
        fwd = states[:, Q_DIM:]
        out[1:-1, Q_DIM:] = 0.5 * (fwd[:-2] + fwd[1:-1])
    return out


class SimDynamics:
    """:class:`mocon.control.tracker.Dynamics` on a simulator backend (MuJoCo by default)."""

    def __init__(self, simulator: SimBackend, body: Any = None, keypoints: bool = False) -> None:
        self.sim = simulator
        self.character = simulator.character
        self.body = body
        self.want_keypoints = keypoints
        if keypoints and body is None:
            raise MoconError("keypoint features need the body model")
        self.rollouts = 0  # candidates simulated so far

    @classmethod
    def create(
        cls, body: Any, shape: Any = None, terrain: Any = None, nthread: int = 2, keypoints: bool = False,
        sim: str = "mujoco",
    ) -> SimDynamics:  # fmt: skip
        """Dynamics of the character for ``body``/``shape`` in the simulator ``sim`` (``mujoco`` or
        ``pybullet``: :func:`mocon.sim.backend.make_simulator`; ``nthread`` threads or processes)."""
        from mocon.character import build_character

        character = build_character(body, shape)
        return cls(make_simulator(sim, character, terrain, workers=nthread), body=body, keypoints=keypoints)

    def close(self) -> None:
        self.sim.close()

    # ----------------------------------------------------------------------------------- protocol
    def reference_states(self, motion: Motion) -> np.ndarray:
        rest_pelvis = self.character.rest_joints[0]
        return central_velocities(motion_states(motion.poses, motion.trans, motion.fps, rest_pelvis))

    def ground_offset(self, states: np.ndarray) -> float | None:
        """The lowest point of the feet (ankle link boxes) over (T, 114) states, metres above z = 0;
        None when the terrain is not the flat ground plane z = 0 (then nothing is shifted)."""
        low = self.foot_lows(states)
        return None if low is None else float(low.min())

    def foot_lows(self, states: np.ndarray) -> np.ndarray | None:
        """(T, 2) height of the lowest point of the left and right foot (ankle link boxes) above z = 0
        per state; None when the terrain is not the flat ground plane z = 0."""
        import mujoco

        m = self.sim.model
        world = np.nonzero(m.geom_bodyid == 0)[0]
        flat = all(
            m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE
            and abs(m.geom_pos[g, 2]) < 1e-9
            and abs(m.geom_quat[g, 0]) > 1 - 1e-9
            for g in world
        )
        if not flat or len(world) == 0:
            return None
        feet = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in ("left_ankle", "right_ankle")]
        if min(feet) < 0:
            return None
        d = mujoco.MjData(m)
        qpos, _ = self.sim.map.to_mujoco(np.atleast_2d(states))
        low = np.empty((len(qpos), 2))
        for t, qp in enumerate(qpos):
            d.qpos[:] = qp
            mujoco.mj_kinematics(m, d)
            for i, g in enumerate(feet):
                rot = d.geom_xmat[g].reshape(3, 3)
                if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
                    depth = np.abs(rot[2]) @ m.geom_size[g]
                else:  # sphere / capsule: radius (+ half length along the axis)
                    capsule = m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE
                    depth = m.geom_size[g, 0] + (abs(rot[2, 2]) * m.geom_size[g, 1] if capsule else 0.0)
                low[t, i] = float(d.geom_xpos[g, 2] - depth)
        return low

    def features(self, states: np.ndarray) -> Features:
        s = np.atleast_2d(np.asarray(states, dtype=np.float64))
        qpos, qvel = self.sim.map.to_mujoco(s)
        kin = self.sim.kin(qpos, qvel)
        return self._features(s, kin["joints"], kin["joint_vel"], kin["com"], kin["com_vel"], kin["ang_mom"])

    def _features(self, s, joints, joint_vel, com, com_vel, ang_mom) -> Features:
        b = s.shape[0]
        kp = self._keypoints(s) if self.want_keypoints else None
        return Features(
            rot=s[:, 3:Q_DIM].reshape(b, 18, 3),
            ang_vel=s[:, Q_DIM + 3 :].reshape(b, 18, 3),
            joints=joints,
            joint_vel=joint_vel,
            com=com,
            com_vel=com_vel,
            ang_mom=ang_mom,
            keypoints=kp,
        )

    def _keypoints(self, states: np.ndarray) -> np.ndarray:
        import torch

        poses, trans = state_to_pose(states, self.character.rest_joints[0])
        shape = torch.as_tensor(np.asarray(self.character.shape, dtype=np.float64))
        with torch.no_grad():
            out = self.body(
                torch.as_tensor(poses, dtype=torch.float64),
                torch.as_tensor(trans, dtype=torch.float64),
                shape,
            )
        return out.keypoints.numpy().astype(np.float64)

    def rollout(
        self, states: np.ndarray, targets: np.ndarray, start_targets: np.ndarray | None = None
    ) -> Rollout:
        """(K, 114) start states, (K, m, 51) targets -> the K*m end results (state-major order);
        ``start_targets`` (K, 51): the targets ramp from these over the frame (None: held)."""
        k = states.shape[0]
        targets = np.asarray(targets, dtype=np.float64).reshape(k, -1, NUM_ACTUATED_DOF)
        fb = self.sim.frame(states, targets, start_targets=start_targets)
        b = k * targets.shape[1]
        self.rollouts += b
        s = fb.state.reshape(b, -1)
        feats = self._features(
            s,
            fb.joints.reshape(b, 24, 3),
            fb.joint_vel.reshape(b, 24, 3),
            fb.com.reshape(b, 3),
            fb.com_vel.reshape(b, 3),
            fb.ang_mom.reshape(b, 3),
        )
        return Rollout(s, feats, fb.foot_contact.reshape(b, 2), ~fb.valid.reshape(b))

    def to_motion(self, states: np.ndarray, like: Motion) -> Motion:
        m = states_to_motion(states, self.character, like.fps)
        m.gender = like.gender
        return m
