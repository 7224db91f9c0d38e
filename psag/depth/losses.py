"""The losses of Consistent Video Depth Estimation (Luo et al. 2020) along flow correspondences.

For a pixel x of frame i with flow correspondence y in frame j, the point lifted with D_i(x) and
moved by the relative camera pose lands at pixel p_ij with depth z_ij in frame j. Spatial
(reprojection) loss: |p_ij - y| (divided by the focal length: an angle); disparity loss:
|1/z_ij - 1/D_j(y)| (times a depth scale: dimensionless). Both vanish for true depth and poses.
"""
from __future__ import annotations

import torch

from psag.depth.camera import lift, project


def bilinear(maps: torch.Tensor, frame: torch.Tensor, uv: torch.Tensor) -> torch.Tensor:
    """Samples of (T, H, W) maps at (frame[n], uv[n]) by bilinear interpolation (uv clamped inside)."""
    T, H, W = maps.shape
    u = uv[:, 0].clamp(0, W - 1 - 1e-4)
    v = uv[:, 1].clamp(0, H - 1 - 1e-4)
    u0, v0 = u.floor().long(), v.floor().long()
    du, dv = u - u0, v - v0
    flat = maps.reshape(-1)
    base = frame * (H * W)

    def at(vv, uu):
        return flat[base + vv * W + uu]

    return ((1 - du) * (1 - dv) * at(v0, u0) + du * (1 - dv) * at(v0, u0 + 1)
            + (1 - du) * dv * at(v0 + 1, u0) + du * dv * at(v0 + 1, u0 + 1))


def gather(maps: torch.Tensor, frame: torch.Tensor, pixels: torch.Tensor) -> torch.Tensor:
    """Values of (T, H, W) maps at integer pixels (N, 2) of frames frame[n]."""
    T, H, W = maps.shape
    p = pixels.long()
    return maps.reshape(-1)[frame * (H * W) + p[:, 1] * W + p[:, 0]]


def correspondence_losses(z_i: torch.Tensor, d_j: torch.Tensor, cam_j_from_cam_i: torch.Tensor, K: torch.Tensor,
                          x: torch.Tensor, y: torch.Tensor, depth_scale: float):
    """Per-correspondence spatial and disparity losses.

    z_i (N,): depth of frame i at pixels x (N, 2); d_j (N,): depth of frame j at the corresponding
    pixels y (N, 2); cam_j_from_cam_i (N, 4, 4) relative poses.
    """
    M = cam_j_from_cam_i
    X_i = lift(x.to(z_i.dtype), z_i, K)
    X_j = (M[:, :3, :3] @ X_i[:, :, None])[:, :, 0] + M[:, :3, 3]
    p, z = project(X_j, K)
    spatial = torch.linalg.norm(p - y, dim=-1) / K[0, 0]
    disparity = (1.0 / z.clamp_min(1e-4) - 1.0 / d_j.clamp_min(1e-4)).abs() * depth_scale
    return spatial, disparity
