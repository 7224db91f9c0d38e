"""Frame pairs sampled across the video and their static flow correspondences.

Pairs (i, i+g) for every gap g of the config and i a multiple of g (Luo et al.'s hierarchy of
short and long baselines). A pair's correspondences are the pixels of frame i whose forward flow is
undone by the backward flow, that are not on a dynamic track in i, and whose target in j is not on one.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from psag.perception.flow import DisFlow, fb_consistent


def sample_pairs(frames: int, gaps) -> list[tuple[int, int]]:
    out = []
    for g in sorted(set(gaps)):
        out += [(i, i + g) for i in range(0, frames - g, g)]
    return out


@dataclass
class PairFlow:
    i: int
    j: int
    fwd: np.ndarray        # (H, W, 2) i -> j
    valid: np.ndarray      # (H, W) forward-backward consistent


def pair_flows(pairs, rgb, flow_fwd, flow_bwd, fb_threshold_px: float, preset: str = "medium") -> list[PairFlow]:
    """Flow of each pair: the perceive stage's for consecutive frames, DIS on the frames otherwise."""
    dis = None
    out = []
    for i, j in pairs:
        if j == i + 1:
            f, b = flow_fwd[i], flow_bwd[i]
        else:
            dis = dis or DisFlow(preset)
            f, b = dis(rgb[i], rgb[j]), dis(rgb[j], rgb[i])
        out.append(PairFlow(i, j, f, fb_consistent(f, b, fb_threshold_px)))
    return out


def static_correspondences(pf: PairFlow, instance: np.ndarray, dynamic: set[int]):
    """(x (N, 2) int pixels of frame i, y (N, 2) float pixels of frame j) on the static scene."""
    H, W = pf.valid.shape
    v, u = np.mgrid[0:H, 0:W]
    y = np.stack([u + pf.fwd[..., 0], v + pf.fwd[..., 1]], -1)
    dyn = np.array(sorted(dynamic), dtype=instance.dtype)
    src_ok = ~np.isin(instance[pf.i], dyn) if len(dyn) else np.ones((H, W), bool)
    yi = np.clip(np.rint(y).astype(int), 0, [W - 1, H - 1])
    dst_ok = ~np.isin(instance[pf.j][yi[..., 1], yi[..., 0]], dyn) if len(dyn) else np.ones((H, W), bool)
    sel = pf.valid & src_ok & dst_ok
    return np.stack([u[sel], v[sel]], -1), y[sel]
