"""Camera geometry in torch (OpenCV convention): SE(3) exponential, lifting and projection."""
from __future__ import annotations

import torch


def hat(w: torch.Tensor) -> torch.Tensor:
    z = torch.zeros_like(w[..., 0])
    return torch.stack([torch.stack([z, -w[..., 2], w[..., 1]], -1),
                        torch.stack([w[..., 2], z, -w[..., 0]], -1),
                        torch.stack([-w[..., 1], w[..., 0], z], -1)], -2)


def so3_exp(w: torch.Tensor) -> torch.Tensor:
    """Rotation matrices of axis-angle vectors (..., 3) (Rodrigues, smooth at zero)."""
    theta2 = (w * w).sum(-1, keepdim=True)[..., None]
    theta = torch.sqrt(theta2 + 1e-12)
    small = theta2 < 1e-8
    a = torch.where(small, 1 - theta2 / 6, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta2 / 24, (1 - torch.cos(theta)) / (theta2 + 1e-12))
    W = hat(w)
    eye = torch.eye(3, dtype=w.dtype).expand(W.shape)
    return eye + a * W + b * (W @ W)


def pose_update(xi: torch.Tensor) -> torch.Tensor:
    """4x4 transforms (..., 4, 4) of twists (..., 6) = (rotation vector, translation)."""
    R = so3_exp(xi[..., :3])
    top = torch.cat([R, xi[..., 3:, None]], -1)
    bottom = torch.zeros((*xi.shape[:-1], 1, 4), dtype=xi.dtype)
    bottom[..., 0, 3] = 1
    return torch.cat([top, bottom], -2)


def lift(uv: torch.Tensor, z: torch.Tensor, K: torch.Tensor) -> torch.Tensor:
    x = (uv[..., 0] - K[0, 2]) / K[0, 0]
    y = (uv[..., 1] - K[1, 2]) / K[1, 1]
    return torch.stack([x * z, y * z, z], -1)


def project(X: torch.Tensor, K: torch.Tensor):
    """Pixels (..., 2) and depths (...) of camera-frame points."""
    z = X[..., 2]
    zs = torch.where(z.abs() < 1e-6, torch.full_like(z, 1e-6), z)
    return torch.stack([K[0, 0] * X[..., 0] / zs + K[0, 2], K[1, 1] * X[..., 1] / zs + K[1, 2]], -1), z


def sample(image: torch.Tensor, uv: torch.Tensor) -> torch.Tensor:
    """Bilinear samples of (H, W) maps at pixels uv (N, 2) (differentiable in both)."""
    H, W = image.shape[-2:]
    g = torch.stack([uv[..., 0] / (W - 1) * 2 - 1, uv[..., 1] / (H - 1) * 2 - 1], -1)
    out = torch.nn.functional.grid_sample(image[None, None], g[None, None], mode="bilinear", align_corners=True)
    return out[0, 0, 0]


def inverse_se3(T: torch.Tensor) -> torch.Tensor:
    """The inverse of rigid transforms (..., 4, 4) without a general matrix inverse."""
    R, t = T[..., :3, :3], T[..., :3, 3:]
    Rt = R.transpose(-1, -2)
    top = torch.cat([Rt, -Rt @ t], -1)
    return torch.cat([top, T[..., 3:, :]], -2)
