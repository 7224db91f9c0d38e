"""Material, mass and centre of mass from the category, checked on solids with known volume and centroid."""
import numpy as np
import pytest

from psag.graph.physical import hull_volume_centroid, mass_and_com, material_of
from tests.graph.scenes import box_points


def test_hull_volume_and_centroid_of_a_box():
    vol, com = hull_volume_centroid(box_points((0.1, 0.0, 0.0), (0.3, 0.1, 0.05), 0.005))
    assert vol == pytest.approx(0.2 * 0.1 * 0.05, rel=1e-6)
    np.testing.assert_allclose(com, [0.2, 0.05, 0.025], atol=1e-9)


def test_the_centroid_of_a_tetrahedron_is_off_its_vertex_mean_when_sampled_unevenly():
    tet = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    extra = np.array([[0.5, 0.5, 0.0]] * 1 + [[0.1, 0.1, 0.0]])          # points on a face: no new volume
    vol, com = hull_volume_centroid(np.vstack([tet, extra]))
    assert vol == pytest.approx(1 / 6)
    np.testing.assert_allclose(com, [0.25, 0.25, 0.25], atol=1e-12)


def test_mass_is_density_times_volume_from_the_category_and_materials_are_presets():
    pts = box_points((0, 0, 0), (0.1, 0.1, 0.02), 0.004)
    mass, com = mass_and_com(pts, "dough")
    assert mass == pytest.approx(1100.0 * 0.1 * 0.1 * 0.02, rel=1e-5)
    assert mass_and_com(pts, "no_such_category")[0] is None
    assert material_of("liquid") == "water" and material_of("dough") == "dough" and material_of("knife") is None
    from psag.sim.materials import MATERIALS            # every preset named is the engine's
    from psag.graph.physical import MATERIAL_PRESET
    assert set(MATERIAL_PRESET.values()) <= set(MATERIALS)


def test_flat_points_have_no_volume():
    flat = np.random.default_rng(0).uniform(size=(50, 3)) * [1, 1, 0]
    vol, com = hull_volume_centroid(flat)
    assert vol == 0.0 and np.allclose(com, flat.mean(0))
