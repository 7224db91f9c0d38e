"""What the depth optimization works on and returns (shared by psag.depth.optimize and
psag.depth.finetune, which therefore need not import each other)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Correspondences:
    i: int
    j: int
    x: np.ndarray          # (N, 2) int pixels of frame i
    y: np.ndarray          # (N, 2) pixels of frame j


@dataclass
class ConsistentDepth:
    depth: np.ndarray                  # (T, H, W) m
    world_from_camera: np.ndarray      # (T, 4, 4), world = camera 0 at the start
    log_scale: np.ndarray              # (T,) the correction's per-frame log-scale
    shift_m: np.ndarray                # (T,)
    losses: list[dict] = field(default_factory=list)      # first and last iteration
    pairs: int = 0
    correspondences: int = 0
    moving: list[list[int]] = field(default_factory=list)  # per consecutive pair: moving track ids
