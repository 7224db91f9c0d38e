"""Contact between two objects' point clouds: min (Chamfer) distance, closest points, smoothed region.

Two objects touch when the smallest distance between their point clouds is under the threshold.
The contact region on dst is a Gaussian-smoothed indicator over dst's points: each dst point gets
the weight sum_i exp(-|p - c_i|^2 / 2 sigma^2) of the dst points c_i within the threshold of src,
normalized to a peak of 1; the region is the points whose weight exceeds `cutoff`, and the contact
distribution their weights normalised to sum 1 (what a KL term compares). This spreads the few
closest points of a noisy cloud over a coherent patch, as the optimization needs.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

MAX_REGION_POINTS = 64


@dataclass
class PairContact:
    src: str
    dst: str
    min_distance: float
    closest_src: np.ndarray
    closest_dst: np.ndarray
    region: np.ndarray            # (k,3) contact region on dst (world)
    weights: np.ndarray           # (k,) the smoothed contact distribution over the region, sums to 1
    normal: np.ndarray | None     # unit, from dst towards src
    area: float                   # m^2, region points times the area each point stands for
    contact: bool


def pair_distance(a: np.ndarray, b: np.ndarray) -> tuple[float, int, int]:
    """Min distance between point sets a and b, and the indices of the closest pair."""
    d, j = cKDTree(b).query(a)
    i = int(np.argmin(d))
    return float(d[i]), i, int(j[i])


def smoothed_region(dst: np.ndarray, src: np.ndarray, threshold: float, sigma: float, cutoff: float) -> np.ndarray:
    """Weights in [0, 1] over dst's points: the Gaussian-smoothed indicator of being within `threshold` of src."""
    near = cKDTree(src).query(dst)[0] <= threshold
    if not near.any():
        return np.zeros(len(dst))
    seeds = dst[near]
    tree = cKDTree(seeds)
    w = np.zeros(len(dst))
    for i, nbrs in enumerate(tree.query_ball_point(dst, 3 * sigma)):
        if nbrs:
            d2 = np.sum((seeds[nbrs] - dst[i]) ** 2, axis=1)
            w[i] = np.exp(-d2 / (2 * sigma ** 2)).sum()
    return w / w.max()


def pair_contact(src_name: str, src: np.ndarray, dst_name: str, dst: np.ndarray, threshold: float,
                 sigma: float, cutoff: float, spacing: float) -> PairContact:
    """The contact record of two point clouds (`spacing`: the clouds' point spacing, for the area)."""
    dist, i, j = pair_distance(src, dst)
    touching = dist <= threshold
    region, weights = np.zeros((0, 3)), np.zeros(0)
    normal, area = None, 0.0
    if touching:
        w = smoothed_region(dst, src, threshold, sigma, cutoff)
        region, weights = dst[w > cutoff], w[w > cutoff]
        area = float(len(region) * spacing ** 2)
        if len(region) > MAX_REGION_POINTS:
            keep = np.linspace(0, len(region) - 1, MAX_REGION_POINTS).astype(int)
            region, weights = region[keep], weights[keep]
        weights = weights / weights.sum() if len(weights) else weights
        # normal: from the region's centre on dst towards the nearby src points
        near_src = src[cKDTree(dst).query(src)[0] <= threshold]
        n = (near_src.mean(0) if len(near_src) else src[i]) - (region.mean(0) if len(region) else dst[j])
        if np.linalg.norm(n) > 1e-9:
            normal = n / np.linalg.norm(n)
    return PairContact(src_name, dst_name, dist, src[i].copy(), dst[j].copy(), region, weights, normal, area, touching)


def pixel_footprint(points: np.ndarray, camera_centre: np.ndarray, fx: float) -> float:
    """The width one pixel covers at a cloud's (median) range: what a cloud's resolution is."""
    return float(np.median(np.linalg.norm(points - camera_centre, axis=1)) / fx)


def frame_contacts(clouds: dict[str, np.ndarray], threshold: float, sigma: float, cutoff: float,
                   spacing: float, near: float | None = None, footprint: dict[str, float] | None = None,
                   threshold_px: float = 0.0) -> list[PairContact]:
    """Contact records of every pair of objects of one frame closer than `near` (default 3x threshold).

    With `footprint` (name -> pixel footprint, m) a pair's threshold is at least `threshold_px` pixels
    of the coarser of the two: touching objects' clouds lie a few pixels apart (mask borders and depth
    edges are dropped), however many millimetres a pixel is."""
    names = sorted(clouds)
    boxes = {n: (clouds[n].min(0), clouds[n].max(0)) for n in names}
    out = []
    for a_i, a in enumerate(names):
        for b in names[a_i + 1:]:
            thr = threshold if footprint is None else max(threshold, threshold_px * max(footprint[a], footprint[b]))
            reach = 3 * thr if near is None else near
            (alo, ahi), (blo, bhi) = boxes[a], boxes[b]
            if np.any(alo - reach > bhi) or np.any(blo - reach > ahi):
                continue
            c = pair_contact(a, clouds[a], b, clouds[b], thr, sigma, cutoff, spacing)
            if c.min_distance <= reach:
                out.append(c)
    return out
