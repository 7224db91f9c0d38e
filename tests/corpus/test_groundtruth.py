"""Ground-truth helpers against analytic cases: contact distances, principal frames, piece tracking."""
import numpy as np
import open3d as o3d
import pytest

import psag.sim as sim
from psag.corpus import groundtruth as G
from psag.corpus import meshes as M
from psag.geometry import pose_matrix, quat_euler_deg


def _sphere_entity(name, c, r):
    mesh = o3d.geometry.TriangleMesh.create_sphere(r, 60)
    return G.rigid_entity(name, mesh, G.surface_samples(mesh, 4000, 0), pose_matrix(c, (1, 0, 0, 0)))


@pytest.mark.parametrize("gap", [0.001, 0.003, 0.0055, 0.02])
def test_rigid_contact_distance_and_flag_follow_the_true_gap(gap):
    a = _sphere_entity("a", (0, 0, 0), 0.03)
    b = _sphere_entity("b", (0.03 + 0.02 + gap, 0.0, 0.0), 0.02)
    c = G.contact(a, b, threshold=0.004, near=0.012)
    if gap > 0.012:
        assert c is None
        return
    # sampled spheres: distances are exact up to the tessellation (< 0.2 mm at 60 segments)
    assert c.distance == pytest.approx(gap, abs=3e-4)
    assert (c.distance <= 0.004) == (gap <= 0.004)
    np.testing.assert_allclose(c.normal, [-1, 0, 0], atol=0.05)   # from dst (b) towards src (a)
    if gap <= 0.004:
        assert len(c.region_dst) > 0
        assert np.all(c.region_dst[:, 0] < 0.03 + 0.02 + gap - 0.02 + 0.01)  # on b's side facing a


def test_material_contact_uses_particle_sphere_surfaces():
    """Particles on a plane 5 mm above a box top, radius 1 mm: surface gap 4 mm."""
    box = M.box((0.05, 0.05, 0.01))
    ent = G.rigid_entity("box", box, G.surface_samples(box, 3000, 1), pose_matrix((0, 0, -0.01), (1, 0, 0, 0)))
    g = np.stack(np.meshgrid(np.linspace(-0.02, 0.02, 9), np.linspace(-0.02, 0.02, 9)), -1).reshape(-1, 2)
    mat = G.material_entity("dough", np.c_[g, np.full(len(g), 0.005)], radius=0.001)
    c = G.contact(ent, mat, threshold=0.0045, near=0.01)
    assert c.distance == pytest.approx(0.004, abs=2e-4)
    assert len(c.region_dst) == min(len(g), G.MAX_CONTACT_POINTS)
    assert G.contact(ent, mat, threshold=0.003, near=0.0035) is None


def test_principal_frame_recovers_axes_and_extents_of_a_rotated_box():
    rng = np.random.default_rng(0)
    ext = np.array([0.12, 0.05, 0.02])
    local = (rng.random((20000, 3)) - 0.5) * ext
    R = pose_matrix((0, 0, 0), quat_euler_deg((30, -20, 50)))[:3, :3]
    c0 = np.array([0.1, -0.2, 0.3])
    c, axes, got_ext, _ = G.principal_frame(local @ R.T + c0)
    np.testing.assert_allclose(c, c0, atol=1e-3)
    np.testing.assert_allclose(got_ext, ext, rtol=0.02)
    np.testing.assert_allclose(np.abs(axes.T @ R), np.eye(3), atol=0.02)
    assert np.linalg.det(axes) > 0
    # axis signs follow the previous frame's (here two axes flipped, still right-handed)
    prev = axes * [-1, -1, 1]
    _, axes2, _, _ = G.principal_frame(local @ R.T + c0, prev_axes=prev)
    assert np.all(np.sum(axes2 * prev, 0) > 0.99)


def _state(points, name="veg"):
    n = len(points)
    z = np.zeros((n, 3, 3), np.float32)
    return sim.ParticleState(points.astype(np.float32), np.zeros((n, 3), np.float32), z, z,
                             np.zeros(n, np.int32), np.zeros(n, np.int32), (name,))


def test_piece_tracker_names_the_parts_of_a_split_body_and_keeps_their_ids():
    g = np.stack(np.meshgrid(*[np.arange(0, 0.06, 0.004)] * 2, np.arange(0, 0.02, 0.004), indexing="ij"), -1)
    pts = g.reshape(-1, 3)
    ids = iter(range(20, 30))
    tr = G.PieceTracker("veg", 3, lambda name: next(ids), link_radius=0.0072, min_fraction=0.04)
    pieces, mask = tr.update(_state(pts))
    assert [p.node for p in pieces] == ["veg"] and set(mask) == {3}
    cut = pts.copy()
    cut[cut[:, 0] > 0.03, 0] += 0.02                   # a 2 cm gap opens at x = 0.03
    pieces, mask = tr.update(_state(cut))
    assert sorted(p.node for p in pieces) == ["veg.1", "veg.2"]
    assert all(p.parent == "veg" for p in pieces) and sorted(tr.splits) == [("veg", "veg.1"), ("veg", "veg.2")]
    left = cut[:, 0] <= 0.03
    assert len(set(mask[left])) == 1 and len(set(mask[~left])) == 1 and set(mask) == {20, 21}
    # next frame, unchanged: same nodes, same ids, no new split
    pieces2, mask2 = tr.update(_state(cut))
    assert sorted(p.node for p in pieces2) == ["veg.1", "veg.2"] and tr.splits == []
    np.testing.assert_array_equal(mask2, mask)
