"""Fixtures and helpers shared by the test modules: the default body model, its physical character,
standing under PD, and a local Ray instance."""

import numpy as np
import pytest

from mocon.body import load_body_model
from mocon.body.skeleton import MOVABLE_JOINTS
from mocon.character import build_character


@pytest.fixture(scope="session")
def body():
    return load_body_model("free")


@pytest.fixture(scope="session")
def char(body):
    return build_character(body)


@pytest.fixture(scope="session")
def local_ray():
    """Ray on this machine with 2 CPUs (loopback only), shared by the tests that distribute jobs."""
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def stand(sim, seconds: float) -> np.ndarray:
    """Root heights while ``sim`` (either backend) holds the rest pose by PD after a push, 30 Hz.

    The paper's gains alone cannot hold the body up as an inverted pendulum (ankle and knee
    stiffness in series, ~340 Nm/rad, is below m g h ~ 450 Nm/rad), so, like the sampler would, the
    targets are corrected every frame: ankle pitch += 2 * lean + 0.3 * lean rate (the body faces -Y).
    A frame that blew up counts as height 0.
    """
    ankles = [3 * [j.name for j in MOVABLE_JOINTS].index(n) for n in ("left_ankle", "right_ankle")]
    s = sim.standing_state()
    s[57 + 6 :] += np.random.default_rng(0).normal(scale=0.3, size=51)  # a push
    fb = sim.frame(s, np.zeros((1, 51)))
    heights = []
    for _ in range(int(seconds * 30)):
        com, cv = fb.com[0, 0], fb.com_vel[0, 0]
        sup = fb.joints[0, 0][[7, 8, 10, 11]].mean(axis=0)
        h = max(com[2] - sup[2], 0.1)
        target = np.zeros(51)
        target[ankles] = 2.0 * (sup[1] - com[1]) / h - 0.3 * cv[1] / h
        fb = sim.frame(fb.state[0, 0], target[None])
        heights.append(fb.state[0, 0, 2] if fb.valid.all() else 0.0)
    return np.array(heights)
