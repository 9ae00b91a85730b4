"""The embedded benchmark's stairs case: the walk on the top tread, seen, fitted against and tracked on
the same steps."""

import numpy as np
import pytest

from mocon.errors import MoconError
from mocon.eval.embedded import embedded_case, embedded_specs, stairs_scene
from mocon.kinematic.scene import Stairs, terrain_height


def test_full_size_has_a_stairs_case():
    groups = [g for *_, g in embedded_specs("full")]
    assert groups.count("stairs") == 1 and groups.count("flat") == 8
    with pytest.raises(MoconError, match="flat or stairs"):
        embedded_case("walk", -90.0, 4, "ramp")


def test_stairs_walk_stands_on_the_top_tread_in_the_simulator():
    from mocon.body import load_body_model
    from mocon.control.dynamics import SimDynamics
    from mocon.control.samplers import make_sampler
    from mocon.control.tracker import Tracker, TrackSettings

    case = embedded_case("walk", -90.0, 12, "stairs")
    st = stairs_scene()
    assert any(isinstance(p, Stairs) for p in case.terrain.parts)
    top = st.step_top(st.count - 1)
    height = terrain_height(case.terrain)
    pelvis = case.sequence.joints[:, 0]
    np.testing.assert_allclose(height(pelvis[:, 0], pelvis[:, 1]), top)  # the whole walk is over the tread
    feet = case.sequence.joints[:, [7, 8, 10, 11]]
    assert (feet[..., 2] > top).all() and feet[..., 2].min() < top + 0.1  # on it, not above or below
    assert case.sequence.keypoints.shape == (12, 17, 3) and case.group == "stairs"

    body = load_body_model("free")
    dyn = SimDynamics.create(body, terrain=case.terrain, nthread=1)
    try:
        settings = TrackSettings.from_config(num_samples=40, num_saved=4)
        res = Tracker(dyn, make_sampler("uniform"), settings).track(case.truth, trials=1, seed=0)
        root = dyn.features(res.best.states).joints[:, 0]
    finally:
        dyn.close()
    assert res.best.success
    # standing on the tread: the pelvis stays ~0.45 m above where it would be on the floor
    assert np.abs(root[:, 2] - pelvis[: len(root), 2]).max() < 0.1
