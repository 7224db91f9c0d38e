"""Anchoring perceived depth on the support plane: the table as z = 0 of a z-up world, per-frame scale.

The depth stage's world is camera 0 and its depth keeps a per-frame scale error (monocular depth
drifts a few percent from frame to frame, which moves every static object by centimetres). The
table is flat and still, so in every frame its points must lie on one plane of the world:
- per frame, a seeded RANSAC plane fit on the table mask's camera-frame points gives the
  plane's normal; the median of those normals in the world is the table's up;
- per frame, the median over the table's pixels of the camera's height above each point along up
  is m_t (a median over pixels, not the fitted plane's distance: the depth's smooth distortion
  tilts each frame's plane by a few degrees, which at an oblique view changes its distance by ~10 %);
- the world plane's offset is chosen so that the median scale is 1 (the metric depth sets the
  overall scale), and frame t's depth is divided by s_t = m_t / h_t, h_t the camera centre's height
  above the world plane;
- the anchored world has z along the plane normal (towards the camera), the origin under camera 0's
  centre, x along camera 0's x axis projected onto the plane.
No ground truth is read: only the perceived depth, the table's mask and the estimated poses.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from psag.graph.errors import GraphError

RANSAC_ITERATIONS = 200  # three-point samples of the plane fit
PLANE_POINTS = 4000       # table points per frame behind the plane fit (a random subset: RANSAC needs few)


@dataclass
class Anchoring:
    scale: np.ndarray             # (T,) depth of frame t is divided by scale[t]
    world_from_camera: np.ndarray  # (T,4,4) camera poses in the anchored (table, z-up) world
    plane_inliers: np.ndarray     # (T,) fraction of table points within the RANSAC distance (nan: frame not fitted)


def camera_points(depth: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(H,W,3) camera-frame points of a z-depth image (pixel centres at integer + 0.5, as psag.graph.points)."""
    h, w = depth.shape
    u, v = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    return np.stack([(u - K[0, 2]) / K[0, 0] * depth, (v - K[1, 2]) / K[1, 1] * depth, depth], axis=-1)


def fit_plane(points: np.ndarray, distance: float, seed: int = 0) -> tuple[np.ndarray, float, float] | None:
    """Unit normal n (pointing to the origin's side), offset d >= 0 with n.x + d = 0 on the plane
    (d = the origin's distance to it), and the inlier fraction; None when too few points."""
    if len(points) < 50:
        return None
    rng = np.random.default_rng(seed)
    if len(points) > PLANE_POINTS:
        points = points[rng.permutation(len(points))[:PLANE_POINTS]]
    points = points.astype(float)
    # RANSAC of our own, seeded: open3d's segment_plane gives other planes for the same seed when
    # another process loads the CPU, which made the depth-source graph irreproducible
    tri = points[rng.integers(0, len(points), (RANSAC_ITERATIONS, 3))]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    lengths = np.linalg.norm(normals, axis=1)
    ok = lengths > 1e-12
    if not ok.any():
        return None
    normals = normals[ok] / lengths[ok, None]
    offsets = -np.einsum("ij,ij->i", normals, tri[ok, 0])
    counts = (np.abs(points @ normals.T + offsets) < distance).sum(0)
    best = int(np.argmax(counts))
    inliers = np.abs(points @ normals[best] + offsets[best]) < distance
    # least squares on the inliers: the plane through their centroid normal to least spread
    centre = points[inliers].mean(0)
    n = np.linalg.svd(points[inliers] - centre, full_matrices=False)[2][-1]  # a unit vector
    d = -float(n @ centre)
    if d < 0:
        n, d = -n, -d
    return n, d, float((np.abs(points @ n + d) < distance).mean())


def anchor_on_table(depth: np.ndarray, K: np.ndarray, world_from_camera: np.ndarray, table: np.ndarray,
                    distance: float = 0.01, min_inliers: float = 0.5) -> Anchoring:
    """The per-frame scales and anchored camera poses of a video, from its depth (T,H,W), intrinsics
    (T,3,3), depth-stage poses (T,4,4) and the table's mask (T,H,W bool). A frame whose table is
    hidden or not planar keeps scale 1 (its neighbours' are not interpolated: drift is not smooth)."""
    T = len(depth)
    planes, fit, points = {}, np.full(T, np.nan), {}
    for t in range(T):
        sel = table[t] & np.isfinite(depth[t]) & (depth[t] > 0)
        points[t] = camera_points(depth[t], K[t])[sel]
        p = fit_plane(points[t], distance, seed=t)
        if p is not None:
            fit[t] = p[2]
            if p[2] >= min_inliers:
                planes[t] = p
    if len(planes) < max(1, T // 4):
        raise GraphError(f"the table plane was found in {len(planes)} of {T} frames (inliers >= {min_inliers:.0%}); "
                         "too few to anchor the reconstruction")
    # world normal of each frame's plane; their median direction is the table's up
    normals = np.array([world_from_camera[t][:3, :3] @ planes[t][0] for t in planes])
    up = np.median(normals, axis=0)
    up /= np.linalg.norm(up)
    centres = world_from_camera[:, :3, 3]
    frames = np.array(sorted(planes))
    # camera height above each table point along up: -up.(R_t X); its median per frame
    d = np.array([np.median(-(points[t] @ (world_from_camera[t][:3, :3].T @ up))) for t in frames])
    # plane up.x = o: camera height h_t = up.c_t - o; scale s_t = d_t / h_t, median 1 => o = median(up.c_t - d_t)
    offset = float(np.median(centres[frames] @ up - d))
    heights = centres @ up - offset
    if np.any(heights[frames] <= 0):
        raise GraphError("the cameras do not all lie above the table plane: the estimated poses or the table mask are wrong")
    scale = np.ones(T)
    scale[frames] = d / heights[frames]
    # anchored world: origin below camera 0, z = up, x = camera 0's x axis in the plane
    x = world_from_camera[0][:3, 0] - (world_from_camera[0][:3, 0] @ up) * up
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(up, [0.0, 1.0, 0.0] if abs(up[1]) < 0.9 else [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    R = np.stack([x, np.cross(up, x), up], axis=1)            # columns: table axes in the depth world
    origin = centres[0] - heights[0] * up
    table_from_world = np.eye(4)
    table_from_world[:3, :3], table_from_world[:3, 3] = R.T, -R.T @ origin
    return Anchoring(scale, table_from_world @ world_from_camera, fit)
