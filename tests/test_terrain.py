"""Terrain: geometry placement (checked with MuJoCo ray casts) and the character landing on it."""

import mujoco
import numpy as np
import pytest
import trimesh

from mocon.body import load_body_model
from mocon.character import build_character
from mocon.errors import MoconError
from mocon.sim import Heightfield, MeshTerrain, Plane, Simulator, Stairs, Terrain, compile_model

PENETRATION_TOL = 0.015  # metres: soft contacts let a 53.5 kg body sink this far at most


@pytest.fixture(scope="module")
def char():
    return build_character(load_body_model("free"))


def _height(model, x, y):
    """Terrain height under (x, y): a ray cast against terrain geoms (group 1) only."""
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    groups = np.array([0, 1, 0, 0, 0, 0], dtype=np.uint8)
    dist = mujoco.mj_ray(
        model, d, np.array([x, y, 5.0]), np.array([0, 0, -1.0]), groups, 1, -1, np.zeros(1, np.int32)
    )
    return 5.0 - dist


def test_plane_and_stairs_geometry(char):
    stairs = Stairs(height=0.12, depth=0.3, count=3, origin=(0.4, 0.0, 0.0), yaw=np.pi / 2)
    m = compile_model(char, Terrain([Plane(), stairs]))
    assert _height(m, 2.0, -2.0) == pytest.approx(0.0, abs=1e-9)
    for i in range(3):  # ascending along +Y
        assert _height(m, 0.4, 0.15 + 0.3 * i) == pytest.approx(stairs.step_top(i), abs=1e-9)
    assert _height(m, 0.4, 1.2) == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(MoconError):
        Stairs(height=0.0)


def test_heightfield_rows_are_y_columns_are_x(char):
    h = np.zeros((5, 9))
    h[1, 7] = 0.3
    m = compile_model(char, Heightfield(h, size=(4.0, 2.0), origin=(1.0, 0.5, 0.0)))
    assert _height(m, 1.0 - 2.0 + 7 * 0.5, 0.5 - 1.0 + 1 * 0.5) == pytest.approx(0.3, abs=1e-6)
    assert _height(m, 1.0 - 2.0 + 1 * 0.5, 0.5 - 1.0 + 3 * 0.5) == pytest.approx(0.0, abs=1e-6)


def _wavy_mesh(path):
    x, y = np.meshgrid(np.linspace(-1.5, 1.5, 13), np.linspace(-1.5, 1.5, 13))
    z = 0.05 * np.sin(2 * x) * np.cos(2 * y)
    verts = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    faces = []
    for i in range(12):
        for j in range(12):
            a = i * 13 + j
            faces += [[a, a + 1, a + 14], [a, a + 14, a + 13]]
    trimesh.Trimesh(verts, np.array(faces), process=False).export(path)


def _drop_and_settle(char, terrain, xy, drop, seconds=4.0):
    with Simulator(char, terrain) as sim:
        m = sim.model
        s = sim.standing_state()
        s[0:2] = xy
        s[2] += drop
        for _ in range(int(seconds * 30)):
            fb = sim.frame(s, np.zeros((1, 51)))
            assert fb.valid.all()
            s = fb.state[0, 0]
        d = mujoco.MjData(m)
        d.qpos[:], d.qvel[:] = fb.qpos[0, 0], fb.qvel[0, 0]
        mujoco.mj_forward(m, d)
        terrain_geoms = m.geom_group == 1
        dists = [d.contact[i].dist for i in range(d.ncon) if terrain_geoms[d.contact[i].geom].any()]
        return s, np.array(dists), fb


def test_lands_on_stairs_without_sinking(char):
    stairs = Stairs(height=0.15, depth=0.8, count=3, origin=(-0.4, 0.0, 0.0), width=2.0)
    s, dists, fb = _drop_and_settle(char, Terrain([Plane(), stairs]), (0.0, 0.0), drop=0.15 + 0.2)
    assert len(dists) > 0 and dists.min() > -PENETRATION_TOL
    assert np.linalg.norm(fb.com_vel[0, 0]) < 0.3  # at rest
    assert fb.joints[0, 0, [10, 11], 2].min() > stairs.step_top(0) - 0.1  # standing on step 1


def test_lands_on_a_mesh_without_sinking(char, tmp_path):
    path = tmp_path / "ground.obj"
    _wavy_mesh(path)
    mesh = MeshTerrain.load(path, pos=(0.0, 0.0, 0.3))
    m = compile_model(char, mesh)
    assert _height(m, 0.0, 0.0) == pytest.approx(0.3, abs=1e-6)
    s, dists, fb = _drop_and_settle(char, mesh, (0.0, 0.0), drop=0.5)
    assert len(dists) > 0 and dists.min() > -PENETRATION_TOL
    assert np.linalg.norm(fb.com_vel[0, 0]) < 0.3
    assert fb.com[0, 0, 2] > 0.3  # on the mesh, not fallen through to z = 0


def test_bad_mesh_is_refused(tmp_path):
    bad = tmp_path / "bad.obj"
    bad.write_text("not a mesh\n")
    with pytest.raises(MoconError):
        MeshTerrain.load(bad)
