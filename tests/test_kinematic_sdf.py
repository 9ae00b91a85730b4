import numpy as np
import pytest
import torch

from mocon.kinematic.scene import Stairs, plane_mesh, stairs_terrain, terrain_height, terrain_mesh
from mocon.kinematic.sdf import SceneSDF, geman_mcclure


def test_stairs_mesh_is_the_simulators_steps_with_the_right_volume_and_heights():
    st = Stairs(height=0.2, depth=0.3, count=3, width=2.0, origin=(0.0, 0.0, 0.0), yaw=np.pi / 2)
    steps = st.to_trimesh()  # the boxes of the MJCF geoms
    assert len(steps.faces) == 3 * 12
    assert steps.volume == pytest.approx(0.3 * 0.2 * (1 + 2 + 3) * 2.0)
    lo, hi = steps.bounds
    assert np.allclose(lo, [-1.0, 0.0, 0.0]) and np.allclose(hi, [1.0, 0.9, 0.6])
    assert len(terrain_mesh(st).faces) == len(stairs_terrain(st).to_trimesh().faces) == 4 * 12
    h = terrain_height(st)
    assert np.allclose(h(np.zeros(5), np.array([-0.5, 0.1, 0.7, 3.0, 0.35])), [0.0, 0.2, 0.6, 0.0, 0.4])
    assert np.allclose(h(np.array([1.2]), np.array([0.5])), [0.0])  # beside the flight


def test_mesh_sdf_matches_plane_and_stairs_geometry():
    bounds = np.array([[-0.8, -0.8, -0.4], [0.8, 1.6, 1.0]])
    plane = SceneSDF.from_mesh(plane_mesh(0.0), bounds=bounds, resolution=33)
    exact = SceneSDF.from_plane(bounds, 0.0, resolution=33)
    pts = np.array([[0.1, 0.2, 0.3], [0.0, 0.0, -0.05], [0.3, -0.2, 0.02]])
    assert np.allclose(plane.sample_numpy(pts), pts[:, 2], atol=1e-6)
    assert np.allclose(exact.sample_numpy(pts), pts[:, 2], atol=1e-9)
    st = Stairs(height=0.2, depth=0.3, count=3, width=3.0, origin=(0.0, 0.0, 0.0), yaw=np.pi / 2)
    sdf = SceneSDF.from_mesh(terrain_mesh(st), bounds=bounds, resolution=49)
    pts = np.array([[0.0, 0.45, 0.5], [0.0, 0.45, 0.35], [0.0, 0.75, 0.7], [0.0, -0.5, 0.1], [0.0, 1.3, 0.1]])
    # on/below a tread, above the top step, over the floor in front, over the floor behind the flight
    assert np.allclose(sdf.sample_numpy(pts), [0.1, -0.05, 0.1, 0.1, 0.1], atol=0.01)


def test_scene_sdf_of_the_ground_slab_is_the_exact_plane_and_other_meshes_are_sampled(monkeypatch):
    """from_scene gives the libigl sampling's values on the ground slab without sampling it, and samples
    any other mesh (the stairs), a box that reaches the slab's sides or a grid reaching so far below its
    top that the bottom face is nearer."""
    bounds = np.array([[-0.8, -0.8, -0.7], [0.8, 1.6, 1.0]])  # the fit's box: feet +- 0.6 m and more
    mesh = SceneSDF.from_mesh(plane_mesh(0.1), bounds=bounds, resolution=17)
    thin = SceneSDF.from_scene(plane_mesh(0.1, thickness=1.0), bounds, resolution=9)  # bottom at -0.9
    assert not np.allclose(thin.values, SceneSDF.from_plane(bounds, 0.1, resolution=9).values)
    sampled = []
    monkeypatch.setattr(SceneSDF, "from_mesh", classmethod(lambda cls, *a, **k: sampled.append(a)))
    ground = SceneSDF.from_scene(plane_mesh(0.1), bounds, resolution=17)
    assert not sampled  # the plane, not libigl
    np.testing.assert_allclose(ground.values, mesh.values, atol=1e-9)
    z = np.linspace(-0.7, 1.0, 17) - 0.1
    np.testing.assert_allclose(ground.values, np.broadcast_to(z, (17, 17, 17)))
    monkeypatch.undo()
    st = Stairs(height=0.2, depth=0.3, count=3, width=3.0, origin=(0.0, 0.0, 0.0), yaw=np.pi / 2)
    stairs = SceneSDF.from_scene(terrain_mesh(st), bounds, resolution=9)
    sampled = SceneSDF.from_mesh(terrain_mesh(st), bounds=bounds, resolution=9)
    np.testing.assert_allclose(stairs.values, sampled.values)
    edge = np.array([[9.5, -0.8, -0.4], [10.5, 1.6, 1.0]])  # past a 20 m slab's side at x = 10
    small = plane_mesh(0.0, size=20.0, thickness=20.0)
    far = SceneSDF.from_scene(small, edge, resolution=9)
    sampled = SceneSDF.from_mesh(small, bounds=edge, resolution=9)
    np.testing.assert_allclose(far.values, sampled.values)
    assert not np.allclose(far.values, SceneSDF.from_plane(edge, 0.0, resolution=9).values)
    # the default ground is under a person 20 m from the origin (vtest.avi's walker from its estimated
    # camera): there its SDF is the height above the plane
    street = np.array([[18.0, 19.0, -0.7], [21.0, 22.0, 1.0]])
    ground = SceneSDF.from_scene(plane_mesh(0.0), street, resolution=9)
    np.testing.assert_allclose(ground.values, SceneSDF.from_plane(street, 0.0, resolution=9).values)


def test_sampling_is_differentiable_and_extends_outside_the_box():
    sdf = SceneSDF.from_plane(np.array([[-1, -1, -0.5], [1, 1, 0.5]]), 0.0, resolution=17)
    p = torch.tensor([[0.2, 0.1, 0.13], [0.0, 0.0, 1.5], [0.0, 0.0, -1.0]], dtype=torch.float64)
    p.requires_grad_(True)
    d = sdf.sample(p)
    assert torch.allclose(d, torch.tensor([0.13, 1.5, -1.0], dtype=torch.float64))
    d.sum().backward()
    assert torch.allclose(p.grad[:, 2], torch.ones(3, dtype=torch.float64))


def test_geman_mcclure():
    x = torch.tensor([0.0, 0.02, 1e3], dtype=torch.float64)
    assert torch.allclose(
        geman_mcclure(x, 0.02), torch.tensor([0.0, 0.5, 1.0], dtype=torch.float64), atol=1e-6
    )


def test_stairs_floor_reaches_a_person_far_from_the_origin():
    """The floor plane of a stairs terrain is under steps 20 m from the origin (as from an estimated
    camera standing there): beside the flight the SDF is the height above it, not the distance to a
    slab's side."""
    st = Stairs(height=0.2, depth=0.3, count=3, width=3.0, origin=(20.0, 0.0, 0.0), yaw=np.pi / 2)
    bounds = np.array([[19.2, -0.8, -0.4], [20.8, 1.6, 1.0]])
    sdf = SceneSDF.from_mesh(terrain_mesh(st), bounds=bounds, resolution=49)
    pts = np.array([[20.0, 0.45, 0.5], [20.0, -0.5, 0.1], [20.0, 1.3, 0.1]])  # tread, floor before, after
    assert np.allclose(sdf.sample_numpy(pts), [0.1, 0.1, 0.1], atol=0.01)
