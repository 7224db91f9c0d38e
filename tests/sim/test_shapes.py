"""Signed distances of the collider shapes against closed forms, and the observables."""
import numpy as np
import pytest

import psag.sim as sim
from psag.sim import observables as obs
from tests.sim.builders import block


def test_primitive_distances_match_closed_forms():
    rng = np.random.default_rng(0)
    p = rng.uniform(-0.1, 0.1, (500, 3)).astype(np.float32)
    box = sim.Shape.box((0.03, 0.02, 0.01))
    q = np.abs(p) - [0.03, 0.02, 0.01]
    ref = np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(1), 0)
    assert np.allclose(box.sdf(p), ref, atol=1e-6)
    assert np.allclose(sim.Shape.sphere(0.04).sdf(p), np.linalg.norm(p, axis=1) - 0.04, atol=1e-6)
    cap = sim.Shape.capsule(0.01, 0.03)
    assert np.allclose(cap.sdf(p), np.linalg.norm(p - np.c_[0 * p[:, :2], np.clip(p[:, 2], -0.03, 0.03)], axis=1) - 0.01,
                       atol=1e-6)
    # a placed shape: the same distances in its own frame
    moved = sim.Shape.box((0.03, 0.02, 0.01), pos=(0.01, 0.0, 0.02), quat=(np.cos(0.3), 0, 0, np.sin(0.3)))
    c, s = np.cos(0.6), np.sin(0.6)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    assert np.allclose(moved.sdf(p), box.sdf((p - [0.01, 0.0, 0.02]) @ R), atol=1e-6)


def test_cup_is_solid_in_its_walls_and_empty_inside():
    cup = sim.Shape.cup(0.04, 0.05, 0.01)
    pts = np.array([[0.0, 0.0, 0.0],       # the cavity
                    [0.035, 0.0, 0.0],     # in the side wall
                    [0.0, 0.0, -0.045],    # in the bottom
                    [0.0, 0.0, 0.06],      # above the open top
                    [0.06, 0.0, 0.0]], np.float32)
    d = cup.sdf(pts)
    assert d[0] > 0 and d[1] < 0 and d[2] < 0 and d[3] > 0 and d[4] > 0
    assert abs(d[0] - 0.03) < 1e-6  # nearest the side wall from the axis


def test_mesh_sdf_matches_the_sphere_it_triangulates():
    import open3d as o3d

    m = o3d.geometry.TriangleMesh.create_sphere(radius=0.05, resolution=40)
    shape = sim.Shape.mesh(np.asarray(m.vertices), np.asarray(m.triangles), voxel=0.004)
    p = np.random.default_rng(1).uniform(-0.07, 0.07, (400, 3)).astype(np.float32)
    assert np.abs(shape.sdf(p) - (np.linalg.norm(p, axis=1) - 0.05)).max() < 0.003


def test_open_mesh_is_refused():
    import open3d as o3d

    m = o3d.geometry.TriangleMesh.create_sphere(radius=0.05, resolution=10)
    tris = np.asarray(m.triangles)[:-4]
    with pytest.raises(ValueError, match="not watertight"):
        sim.Shape.mesh(np.asarray(m.vertices), tris)


def test_observables_count_pieces_and_read_heights(small_box):
    cfg = sim.SimConfig(**small_box)
    a = block("a", sim.material("dough"), (0.02, 0.02, 0.01), (0.06, 0.1, 0.06), cfg.dx)
    b = block("b", sim.material("dough"), (0.02, 0.02, 0.02), (0.14, 0.1, 0.07), cfg.dx)
    two = sim.ParticleBody("ab", a.material, np.concatenate([a.points, b.points]), particle_volume=a.particle_volume)
    s = sim.Simulator(sim.Scene(cfg, [two]))
    labels, n = obs.components(s.state(), "ab", radius=0.75 * cfg.dx)
    assert n == 2 and set(labels) == {0, 1}
    assert (labels == 0).sum() == len(b.points)  # the bigger piece first
    hm = obs.height_map(s.state(), "ab", (0.0, 0.0), (0.2, 0.2), 0.01)
    assert abs(np.nanmax(hm[3:9, 8:12]) - 0.07) < 0.004 and abs(np.nanmax(hm[12:16, 8:12]) - 0.09) < 0.004
    assert np.isnan(hm[0, 0])
    assert s.state().of_material("dough").all()
