"""The simulator interface both backends implement, and the factory that picks one by name.

A backend simulates one 30 Hz sampling frame for K start states x N candidate targets and returns a
:class:`~mocon.sim.rollout.FrameBatch` built from the same 114-D states (:mod:`mocon.sim.state`):

* ``"mujoco"`` (default): :class:`mocon.sim.rollout.Simulator`, ``mujoco.rollout`` on a thread pool
  (``nthread``).
* ``"pybullet"``: :class:`mocon.sim.pybullet_backend.PyBulletSimulator`, the paper's simulator
  configuration, candidates split over a pool of worker processes (``workers``).

Both carry ``map`` (:class:`~mocon.sim.state.StateMap`) and ``kin``
(:class:`~mocon.sim.rollout.Kinematics`) of the same character, so features of any 114-D state are
computed the same way whichever backend simulated it.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from mocon.errors import MoconError
from mocon.sim.rollout import FrameBatch

BACKENDS = ("mujoco", "pybullet")


@runtime_checkable
class SimBackend(Protocol):
    """What the tracker needs from a simulator."""

    character: Any
    substeps: int  # control steps per sampling frame (8)
    dt: float  # control step (1/240 s)
    map: Any  # StateMap: 114-D <-> MuJoCo qpos/qvel layout
    kin: Any  # Kinematics: joints, velocities, centre of mass of 114-D states (via map)

    def standing_state(self) -> np.ndarray: ...

    def frame(
        self, states: np.ndarray, targets: np.ndarray, *, start_targets: np.ndarray | None = None
    ) -> FrameBatch: ...

    def close(self) -> None: ...

    def __enter__(self) -> Any: ...

    def __exit__(self, *exc: object) -> None: ...


def make_simulator(
    name: str, character: Any, terrain: Any = None, *, workers: int = 2, **kwargs: Any
) -> SimBackend:
    """The simulator ``name`` ("mujoco" or "pybullet") for ``character`` on ``terrain``.

    ``workers`` is the parallelism: MuJoCo rollout threads, or PyBullet worker processes (0 = in
    this process). Other keyword arguments go to the backend's constructor.
    """
    key = str(name).strip().lower()
    if key == "mujoco":
        from mocon.sim.rollout import Simulator

        return Simulator(character, terrain, nthread=workers, **kwargs)
    if key == "pybullet":
        from mocon.sim.pybullet_backend import PyBulletSimulator

        return PyBulletSimulator(character, terrain, workers=workers, **kwargs)
    raise MoconError(f"unknown simulator {name!r}: choose one of {', '.join(BACKENDS)}")
