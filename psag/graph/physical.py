"""What a node is made of, from its category (never from the scene): engine material, mass, centre of mass.

The material of a deformable category is the engine preset grounding simulates it with
(psag.sim.MATERIALS names); a rigid category has none (null). Mass is an estimate: the volume of
the convex hull of the node's shape (the fitted library shape for a rigid node, its points for a
deformable one) times the density of the category's usual material. A hull fills cavities, so for
hollow things (the cup, the carton) the density is the solid-equivalent of a thin-walled one. The
centre of mass is the hull's volume centroid, in the node frame: NUNOCS's canonical origin.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

# category -> engine preset (psag.sim.MATERIALS) of the deformable categories
MATERIAL_PRESET = {"avocado": "avocado_flesh", "pizza": "pizza", "cucumber": "cucumber", "tomato": "tomato",
                   "dough": "dough", "liquid": "water", "banana": "banana"}
# kg/m^3: the presets' densities for materials; for rigid categories their usual material, hollow
# ones (cup, carton, mug, bottle: thin walls, about 5% of their hull) as a solid equivalent
DENSITY = {"avocado": 1050.0, "pizza": 900.0, "cucumber": 950.0, "tomato": 1000.0, "dough": 1100.0,
           "liquid": 1000.0, "banana": 1050.0, "pit": 1100.0, "apple": 850.0,
           "knife": 7800.0 * 0.4,            # steel blade, the hull about 40% filled (thin blade, handle)
           "slicer": 7800.0 * 0.3, "rolling_pin": 700.0, "board": 700.0, "table": 700.0,
           "cup": 120.0, "carton": 60.0, "mug": 150.0, "bottle": 100.0}


def material_of(category: str | None) -> str | None:
    return MATERIAL_PRESET.get(category or "")


def hull_volume_centroid(points: np.ndarray) -> tuple[float, np.ndarray]:
    """Volume (m^3) and volume centroid of the convex hull of `points` (the points' mean and 0 if flat)."""
    points = np.asarray(points, float)
    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        return 0.0, points.mean(0)
    inner = points[hull.vertices].mean(0)
    tets = points[hull.simplices]                          # (k,3,3) faces, each a tetrahedron with `inner`
    vol = np.abs(np.einsum("ij,ij->i", tets[:, 0] - inner, np.cross(tets[:, 1] - inner, tets[:, 2] - inner))) / 6
    if vol.sum() <= 0:
        return 0.0, points.mean(0)
    centroids = (tets.sum(1) + inner) / 4
    return float(vol.sum()), (vol[:, None] * centroids).sum(0) / vol.sum()


def mass_and_com(points_node: np.ndarray, category: str | None) -> tuple[float | None, np.ndarray]:
    """Estimated mass (kg, None for a category of unknown density) and centre of mass (node frame)."""
    vol, com = hull_volume_centroid(points_node)
    rho = DENSITY.get(category or "")
    return (round(rho * vol, 6) if rho is not None else None), com
