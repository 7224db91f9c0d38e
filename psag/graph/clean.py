"""Robust per-object clouds from perceived depth and masks: what bleeds across object edges is dropped.

Estimated depth is blurred across object edges and a perceived mask's boundary wanders by a pixel
or so, so the pixels along a mask's border and across a depth discontinuity land between the
object and what lies behind it ("flying" points); they inflate boxes and make objects touch what
they stand in front of. Three steps, each cheap:
- `reliable_pixels`: mask pixels one pixel inside their mask (erosion) and off depth edges (a
  relative depth step to a neighbour above `edge_step`, dilated by one pixel);
- statistical outliers of the voxel-downsampled cloud (open3d);
- clusters (open3d DBSCAN): the largest and those at least `keep_fraction` of it stay (an object cut
  in two by an occluder keeps both parts; a fringe of bleeding points goes).
"""
from __future__ import annotations

import numpy as np
import open3d as o3d

EDGE_STEP = 0.08          # relative depth step to a neighbour that marks a depth edge (the noise is ~1-5 %)
KEEP_FRACTION = 0.3       # clusters with at least this share of the largest one stay


def _shifted_max(a: np.ndarray) -> np.ndarray:
    """Max over each pixel's 4-neighbourhood (itself included), edges replicated."""
    p = np.pad(a, 1, mode="edge")
    return np.maximum.reduce([p[1:-1, 1:-1], p[:-2, 1:-1], p[2:, 1:-1], p[1:-1, :-2], p[1:-1, 2:]])


def depth_edges(depth: np.ndarray, edge_step: float = EDGE_STEP) -> np.ndarray:
    """Pixels at a depth discontinuity (relative step to a 4-neighbour above edge_step), dilated by one pixel."""
    z = np.where(np.isfinite(depth) & (depth > 0), depth, np.nan)
    step = np.zeros(z.shape, bool)
    with np.errstate(invalid="ignore"):
        dx = np.abs(np.diff(z, axis=1)) / np.fmin(z[:, 1:], z[:, :-1])
        dy = np.abs(np.diff(z, axis=0)) / np.fmin(z[1:], z[:-1])
        ex, ey = ~(dx <= edge_step), ~(dy <= edge_step)      # nan (invalid depth) counts as an edge
    step[:, 1:] |= ex
    step[:, :-1] |= ex
    step[1:] |= ey
    step[:-1] |= ey
    return _shifted_max(step.astype(np.uint8)).astype(bool)


def interior(instance: np.ndarray) -> np.ndarray:
    """Pixels whose 4-neighbours all carry their own mask id (a one-pixel erosion of every mask)."""
    p = np.pad(instance, 1, mode="edge")
    c = p[1:-1, 1:-1]
    return (p[:-2, 1:-1] == c) & (p[2:, 1:-1] == c) & (p[1:-1, :-2] == c) & (p[1:-1, 2:] == c)


def reliable_pixels(depth: np.ndarray, instance: np.ndarray, edge_step: float = EDGE_STEP) -> np.ndarray:
    """Pixels whose depth belongs to their mask's object: inside the mask and off depth edges."""
    return interior(instance) & ~depth_edges(depth, edge_step)


def main_clusters(points: np.ndarray, eps: float, keep_fraction: float = KEEP_FRACTION, min_points: int = 4) -> np.ndarray:
    """The points of the largest DBSCAN cluster and of every cluster at least keep_fraction of it."""
    if len(points) < 2 * min_points:
        return points
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(float)))
    labels = np.asarray(pcd.cluster_dbscan(eps, min_points))
    if (labels < 0).all():
        return points
    sizes = np.bincount(labels[labels >= 0])
    keep = np.flatnonzero(sizes >= keep_fraction * sizes.max())
    return points[np.isin(labels, keep)]


def robust_cloud(points: np.ndarray, voxel: float) -> np.ndarray:
    """A voxel-downsampled cloud without its statistical outliers and stray clusters."""
    if len(points) <= 20:
        return points
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(float)))
    pts = np.asarray(pcd.remove_statistical_outlier(nb_neighbors=16, std_ratio=2.0)[0].points)
    return main_clusters(pts, eps=3.0 * voxel)
