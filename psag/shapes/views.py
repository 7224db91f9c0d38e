"""Partial, noisy views of a shape (what one camera sees) and the canonical frame the encoder reads.

A view keeps the surface points seen from a random viewpoint, not hidden behind others (open3d's
hidden point removal), crops a random slab away as an occluder would, thins them as the stage's
voxel grid does, adds Gaussian noise and resamples to a fixed count. `perceived_noise` makes a view
look like what perceived depth gives: noise along the viewing rays (monocular depth errs in range,
not sideways) of a strength drawn per view, and a few points far off along their ray (the flying
points the stage's cleaning leaves). `canonical` puts any cloud (a view or an observation) in its
principal frame, unit radius, with its log extents as the size cue the encoder also gets.
"""
from __future__ import annotations

import numpy as np
import open3d as o3d


def partial_view(points: np.ndarray, rng: np.random.Generator, noise: float, n_out: int, with_eye: bool = False):
    """One partial view of a shape, in the shape's frame (and the viewpoint, with_eye). Most views look
    from above (objects stand in their category frame, z up, and the camera looks down at the table),
    the rest from anywhere."""
    p = points
    radius = float(np.linalg.norm(p - p.mean(0), axis=1).max())
    d = rng.normal(size=3)
    if rng.uniform() < 0.7:
        d[2] = abs(d[2]) + 0.5
    eye = p.mean(0) + d / np.linalg.norm(d) * 4 * radius
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(p))
    _, idx = pcd.hidden_point_removal(eye, radius * 100)
    vis = p[np.asarray(idx)]
    if rng.uniform() < 0.5 and len(vis) > 40:            # an occluder takes a slab off one side
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        s = vis @ d
        keep = s < np.quantile(s, rng.uniform(0.6, 0.95))
        vis = vis[keep]
    # the stage sees voxel-downsampled depth points: thin the view the same way (2-5 mm voxels)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(vis))
    thinned = np.asarray(pcd.voxel_down_sample(float(rng.uniform(0.002, 0.005))).points)
    vis = thinned if len(thinned) >= 16 else vis
    vis = vis + rng.normal(scale=noise, size=vis.shape)
    out = resample(vis, n_out, rng)
    return (out, eye) if with_eye else out


def perceived_noise(points: np.ndarray, eye: np.ndarray, rng: np.random.Generator, depth_noise: float,
                    outlier_fraction: float) -> np.ndarray:
    """Points moved along their viewing rays from `eye`: Gaussian of a std drawn uniformly in [0, depth_noise]
    (clean and noisy views both), and `outlier_fraction` of them by three times depth_noise."""
    if depth_noise <= 0:
        return points
    ray = points - eye
    ray /= np.maximum(np.linalg.norm(ray, axis=1, keepdims=True), 1e-12)
    along = rng.normal(scale=rng.uniform(0, depth_noise), size=len(points))
    out = rng.uniform(size=len(points)) < outlier_fraction
    along[out] = rng.normal(scale=3 * depth_noise, size=int(out.sum()))
    return points + along[:, None] * ray


def resample(points: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    idx = rng.choice(len(points), n, replace=len(points) < n)
    return points[idx]


def canonical(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points in their principal frame scaled to unit max radius, and log10 of the sorted extents (m)."""
    c = points.mean(0)
    q = points - c
    w, V = np.linalg.eigh(np.cov(q.T) + 1e-12 * np.eye(3))
    V = V[:, np.argsort(-w)]
    local = q @ V
    for k in range(3):                                   # sign: heavier tail positive (skewness)
        if np.mean(local[:, k] ** 3) < 0:
            local[:, k] *= -1
    ext = local.max(0) - local.min(0)
    r = float(np.linalg.norm(local, axis=1).max()) or 1.0
    return (local / r).astype(np.float32), np.log10(np.maximum(ext, 1e-4)).astype(np.float32)
