"""Partial, noisy views of a shape (what one camera sees) and the canonical frame the encoder reads.

A view keeps the surface points that face a random viewpoint and are not hidden behind others
(open3d's hidden point removal), crops a random slab away as an occluder would, adds Gaussian
noise and resamples to a fixed count. `canonical` puts any cloud (a view or an observation) in its
principal frame, unit radius, with its log extents as the size cue the encoder also gets.
"""
from __future__ import annotations

import numpy as np
import open3d as o3d
from scipy.spatial.transform import Rotation


def partial_view(points: np.ndarray, rng: np.random.Generator, noise: float, n_out: int) -> np.ndarray:
    R = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
    p = points @ R.T
    radius = float(np.linalg.norm(p - p.mean(0), axis=1).max())
    eye = p.mean(0) + rng.normal(size=3) / 1.0
    eye = p.mean(0) + (eye - p.mean(0)) / np.linalg.norm(eye - p.mean(0)) * 4 * radius
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(p))
    _, idx = pcd.hidden_point_removal(eye, radius * 100)
    vis = p[np.asarray(idx)]
    if rng.uniform() < 0.5 and len(vis) > 40:            # an occluder takes a slab off one side
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        s = vis @ d
        keep = s < np.quantile(s, rng.uniform(0.6, 0.95))
        vis = vis[keep]
    vis = vis + rng.normal(scale=noise, size=vis.shape)
    return resample(vis, n_out, rng)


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
