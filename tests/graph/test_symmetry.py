"""Symmetry-aware orientation error on shapes whose symmetries are known analytically."""
import numpy as np
import open3d as o3d
from scipy.spatial.transform import Rotation

from psag.graph.symmetry import NONE, symmetric_angle_deg, symmetries
from psag.shapes.library import sample_surface

rot = lambda v, deg: Rotation.from_rotvec(np.asarray(v, float) / np.linalg.norm(v) * np.radians(deg)).as_matrix()


def samplings(mesh):
    return sample_surface(mesh, 3000, 0)[0], sample_surface(mesh, 3000, 1)[0]


def box(x, y, z):
    return samplings(o3d.geometry.TriangleMesh.create_box(x, y, z).translate((-x / 2, -y / 2, -z / 2)))


def cylinder(r, h):
    return samplings(o3d.geometry.TriangleMesh.create_cylinder(r, h, 64))


def test_a_box_of_three_extents_has_the_four_half_turns_and_no_axis():
    s = symmetries(*box(0.3, 0.2, 0.05))
    assert len(s.discrete) == 4 and s.axis is None
    assert all(abs(abs(np.trace(S)) - (3 if np.allclose(S, np.eye(3)) else 1)) < 1e-9 for S in s.discrete)


def test_a_square_box_has_eight_and_a_cube_twenty_four():
    assert len(symmetries(*box(0.1, 0.1, 0.3)).discrete) == 8
    assert len(symmetries(*box(0.1, 0.1, 0.1)).discrete) == 24


def test_a_cylinder_has_its_axis():
    s = symmetries(*cylinder(0.04, 0.1))             # open3d's cylinder: axis z
    np.testing.assert_allclose(np.abs(s.axis), [0, 0, 1])
    assert len(s.discrete) >= 2                     # the half-turn across the axis too


def test_an_asymmetric_shape_has_none():
    l_shape = o3d.geometry.TriangleMesh.create_box(0.12, 0.03, 0.02) + \
        o3d.geometry.TriangleMesh.create_box(0.03, 0.08, 0.02).translate((0, 0.03, 0))
    s = symmetries(*samplings(l_shape))
    assert len(s.discrete) == 1 and s.axis is None


def test_error_ignores_what_the_symmetry_hides_and_keeps_the_rest():
    R = rot((0.3, -0.5, 0.8), 40)
    cyl, bx = symmetries(*cylinder(0.04, 0.1)), symmetries(*box(0.3, 0.2, 0.05))
    spin = R @ rot((0, 0, 1), 73)                                   # a turn about the cylinder's axis
    assert symmetric_angle_deg(spin, R, cyl) < 1e-6
    assert abs(symmetric_angle_deg(spin, R, NONE) - 73) < 1e-6      # raw: the whole turn
    tilt = R @ rot((0, 0, 1), 73) @ rot((1, 0, 0), 7)                # plus a 7 deg tilt of the axis
    assert abs(symmetric_angle_deg(tilt, R, cyl) - 7) < 1e-6
    flip = R @ rot((0, 1, 0), 180) @ rot((1, 0, 0), 4)             # upside down (a box's half-turn) and 4 deg
    assert abs(symmetric_angle_deg(flip, R, bx) - 4) < 1e-6
    assert abs(symmetric_angle_deg(R @ rot((0, 0, 1), 90), R, bx) - 90) < 1e-6   # a quarter turn is not one
