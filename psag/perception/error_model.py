"""The error model of the `oracle` backend: what a monocular depth net and an open-vocabulary
detector + segmenter do wrong on video, applied to the ground truth (parameters: perceive.oracle).

Depth: D = blur(D_gt) * s_t * exp(F_t) * (1 + n) + b_t, with a smooth per-frame scale drift s_t and
shift b_t (AR(1) over frames), a low-frequency multiplicative field F_t (bicubic over a coarse random
grid, drifting over frames) and per-pixel noise n. The depth stage's correction is per-frame scale,
shift and a coarser bilinear field, so blur, noise and the finer field are beyond it.
Masks: boundaries shifted by a smooth random displacement, objects missed at random, spurious blobs.
"""
from __future__ import annotations

import cv2
import numpy as np

from psag.perception.config import DepthErrorConfig, DetectionErrorConfig


def ar1(rng: np.random.Generator, n: int, sigma: float, corr_frames: float) -> np.ndarray:
    """A stationary AR(1) series of length n with std sigma and correlation time corr_frames."""
    rho = float(np.exp(-1.0 / corr_frames))
    x = np.empty(n)
    x[0] = rng.normal(0.0, sigma)
    for t in range(1, n):
        x[t] = rho * x[t - 1] + np.sqrt(1 - rho ** 2) * rng.normal(0.0, sigma)
    return x


def smooth_field(rng: np.random.Generator, cells: int, H: int, W: int) -> np.ndarray:
    """A unit-std random field, bicubic over a (cells+1)^2 grid of normal values."""
    grid = rng.normal(size=(cells + 1, cells + 1)).astype(np.float32)
    return cv2.resize(grid, (W, H), interpolation=cv2.INTER_CUBIC)


def corrupt_depth(depth: np.ndarray, cfg: DepthErrorConfig, rng: np.random.Generator) -> np.ndarray:
    """(T, H, W) ground-truth depth -> (T, H, W) depth as a monocular estimator would give it."""
    T, H, W = depth.shape
    log_s = ar1(rng, T, cfg.scale_sigma, cfg.scale_corr_frames)
    shift = ar1(rng, T, cfg.shift_sigma_m, cfg.scale_corr_frames)
    rho = 1.0 - cfg.distortion_drift
    field = smooth_field(rng, cfg.distortion_cells, H, W)
    out = np.empty_like(depth, dtype=np.float32)
    for t in range(T):
        if t:
            field = rho * field + np.sqrt(max(0.0, 1 - rho ** 2)) * smooth_field(rng, cfg.distortion_cells, H, W)
        d = depth[t].astype(np.float32)
        if cfg.edge_blur_px > 0:
            d = cv2.GaussianBlur(d, (0, 0), cfg.edge_blur_px)
        noise = rng.normal(0.0, cfg.noise_sigma, size=(H, W)).astype(np.float32)
        d = d * np.exp(log_s[t] + cfg.distortion_sigma * field) * (1.0 + noise) + shift[t]
        out[t] = np.maximum(d, 0.05 * depth[t].min() + 1e-3)
    return out


def jitter_mask(mask: np.ndarray, amplitude_px: float, rng: np.random.Generator) -> np.ndarray:
    """`mask` with its boundary moved by a smooth random displacement of about amplitude_px."""
    if amplitude_px <= 0:
        return mask.copy()
    H, W = mask.shape
    cells = max(2, min(H, W) // 8)
    dx = smooth_field(rng, cells, H, W) * amplitude_px
    dy = smooth_field(rng, cells, H, W) * amplitude_px
    v, u = np.mgrid[0:H, 0:W].astype(np.float32)
    out = cv2.remap(mask.astype(np.uint8), u + dx, v + dy, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT)
    return out.astype(bool)


def spurious_masks(shape: tuple[int, int], cfg: DetectionErrorConfig, rng: np.random.Generator) -> list[np.ndarray]:
    """Blobs where nothing of the prompt is (a detector's false positives), Poisson many."""
    H, W = shape
    out = []
    for _ in range(rng.poisson(cfg.spurious_rate)):
        m = np.zeros((H, W), np.uint8)
        c = (int(rng.integers(0, W)), int(rng.integers(0, H)))
        axes = tuple(max(1, int(cfg.spurious_size_px * f)) for f in rng.uniform(0.5, 1.5, 2))
        cv2.ellipse(m, c, axes, float(rng.uniform(0, 180)), 0, 360, 1, -1)
        out.append(m.astype(bool))
    return out
