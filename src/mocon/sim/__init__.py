"""Simulation of the character: its MJCF, 114-D state, terrain, batched rollouts (MuJoCo)."""

from mocon.sim.mjcf import character_mjcf
from mocon.sim.rollout import FrameBatch, Kinematics, Simulator, compile_model
from mocon.sim.state import STATE_DIM, StateMap, motion_states, state_to_pose, states_to_motion
from mocon.sim.terrain import Heightfield, MeshTerrain, Plane, Stairs, Terrain

__all__ = [
    "STATE_DIM",
    "FrameBatch",
    "Heightfield",
    "Kinematics",
    "MeshTerrain",
    "Plane",
    "Simulator",
    "StateMap",
    "Stairs",
    "Terrain",
    "character_mjcf",
    "compile_model",
    "motion_states",
    "state_to_pose",
    "states_to_motion",
]
