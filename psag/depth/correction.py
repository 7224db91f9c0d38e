"""The per-video depth correction optimized for every backend but `models` (the counterpart of
fine-tuning the depth network): per frame a log-scale, a shift and a smooth multiplicative field,
bilinear over a coarse grid of knots: D_t = D_raw_t * exp(a_t + G_t(x)) + b_t * depth_scale.
`at` evaluates it at sampled pixels only (what the optimization needs), `forward` on whole maps.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F

from psag.depth.losses import bilinear


class DepthCorrection(torch.nn.Module):
    def __init__(self, frames: int, field_cells: int, depth_scale: float):
        super().__init__()
        self.depth_scale = float(depth_scale)
        self.log_scale = torch.nn.Parameter(torch.zeros(frames, dtype=torch.float64))
        self.shift = torch.nn.Parameter(torch.zeros(frames, dtype=torch.float64))
        k = field_cells + 1
        self.field = torch.nn.Parameter(torch.zeros(frames, k, k, dtype=torch.float64)) if field_cells else None

    def field_maps(self, H: int, W: int) -> torch.Tensor:
        if self.field is None:
            return torch.zeros((len(self.log_scale), H, W), dtype=torch.float64)
        return F.interpolate(self.field[:, None], size=(H, W), mode="bilinear", align_corners=True)[:, 0]

    def forward(self, raw: torch.Tensor) -> torch.Tensor:
        """Corrected depth (T, H, W) of raw depth (T, H, W)."""
        T, H, W = raw.shape
        gain = torch.exp(self.log_scale[:, None, None] + self.field_maps(H, W))
        return raw * gain + self.shift[:, None, None] * self.depth_scale

    def at(self, raw_values: torch.Tensor, frame: torch.Tensor, uv: torch.Tensor, shape: tuple[int, int]) -> torch.Tensor:
        """Corrected depth at pixels uv (N, 2) of frames frame (N,), from the raw depth there."""
        gain = self.log_scale[frame]
        if self.field is not None:
            H, W = shape
            k = self.field.shape[-1] - 1
            knots = torch.stack([uv[:, 0] * (k / (W - 1)), uv[:, 1] * (k / (H - 1))], -1)
            gain = gain + bilinear(self.field, frame, knots)
        return raw_values * torch.exp(gain) + self.shift[frame] * self.depth_scale

    def anchor(self) -> torch.Tensor:
        """Zero when the video's mean correction is the identity: the raw depth keeps the metric scale."""
        a = self.log_scale.mean() ** 2 + self.shift.mean() ** 2
        if self.field is not None:
            a = a + (self.field.mean(0) ** 2).mean()
        return a

    def field_energy(self) -> torch.Tensor:
        return (self.field ** 2).mean() if self.field is not None else torch.zeros((), dtype=torch.float64)
