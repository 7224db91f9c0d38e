"""Pinhole geometry in the OpenCV convention (x right, y down, z forward), numpy."""
from __future__ import annotations

import numpy as np


def pixel_grid(H: int, W: int) -> np.ndarray:
    """(H, W, 2) pixel centre coordinates (u, v) with u = column, v = row."""
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    return np.stack([u, v], -1)


def backproject(depth: np.ndarray, K: np.ndarray, uv: np.ndarray | None = None) -> np.ndarray:
    """Camera-frame points (..., 3) of depth z at pixels uv (default: every pixel of the map)."""
    if uv is None:
        uv = pixel_grid(*depth.shape)
    x = (uv[..., 0] - K[0, 2]) / K[0, 0]
    y = (uv[..., 1] - K[1, 2]) / K[1, 1]
    return np.stack([x * depth, y * depth, depth], -1)


def project(X: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Pixels (..., 2) of camera-frame points (..., 3)."""
    z = np.where(np.abs(X[..., 2]) < 1e-9, 1e-9, X[..., 2])
    return np.stack([K[0, 0] * X[..., 0] / z + K[0, 2], K[1, 1] * X[..., 1] / z + K[1, 2]], -1)


def semantic_point_cloud(depth: np.ndarray, instance: np.ndarray, K: np.ndarray,
                         world_from_camera: np.ndarray | None = None):
    """Points (N, 3) of the pixels with an instance (camera frame, or world with a pose) and their ids."""
    sel = instance > 0
    X = backproject(depth, K)[sel]
    if world_from_camera is not None:
        X = X @ world_from_camera[:3, :3].T + world_from_camera[:3, 3]
    return X.astype(np.float32), instance[sel]
