"""What the tasks judge success by, computed from a simulator state."""
from __future__ import annotations

import numpy as np

from .kernels import eval_shape_sdf
from .state import ParticleState


def components(state: ParticleState, body: str, radius: float, min_fraction: float = 0.02):
    """Connected pieces of one body: particles closer than ``radius`` are linked.

    Returns (labels per particle of the body, -1 for crumbs below ``min_fraction`` of the body,
    number of pieces).
    """
    return point_components(state.x[state.of(body)], radius, min_fraction)


def point_components(pts: np.ndarray, radius: float, min_fraction: float = 0.02):
    """`components` of a bare point set (a body's particles read back from a file): pieces in order
    of decreasing size, labels -1 for crumbs with fewer than ``min_fraction`` of the points."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    pts = np.asarray(pts)
    if len(pts) == 0:
        return np.zeros(0, int), 0
    pairs = cKDTree(pts).query_pairs(radius, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(pts), len(pts)))
    _, labels = connected_components(graph, directed=False)
    sizes = np.bincount(labels)
    keep = np.where(sizes >= min_fraction * len(pts))[0]
    order = keep[np.argsort(-sizes[keep])]
    remap = -np.ones(len(sizes), int)
    remap[order] = np.arange(len(order))
    return remap[labels], len(order)


def signed_distance(sim, collider: str, points) -> np.ndarray:
    """Signed distance of world points to a collider at its current pose (min over its shapes)."""
    i = sim._collider_index(collider)
    pos, quat = sim.tool_pose(collider) if sim.colliders[i].kinematic else (sim.colliders[i].pos, sim.colliders[i].quat)
    pts = np.asarray(points, np.float32).reshape(-1, 3)
    return np.min([eval_shape_sdf(s, pts, pos, quat) for s in sim.colliders[i].shapes], axis=0)


def fraction_inside(sim, collider: str, body: str, state: ParticleState | None = None,
                    margin: float | None = None) -> float:
    """Mass fraction of a body inside a container's cavity.

    Particles within ``margin`` (default a quarter cell) outside the cavity still count: the
    contact holds material at the cavity's surface, not strictly inside it.
    """
    i = sim._collider_index(collider)
    c = sim.colliders[i]
    if c.cavity is None:
        raise ValueError(f"collider {collider!r} has no cavity; give it one to measure what lies inside")
    state = state or sim.state()
    sel = state.of(body)
    pos, quat = sim.tool_pose(collider) if c.kinematic else (c.pos, c.quat)
    inside = inside_cavity(c.cavity, pos, quat, state.x[sel], 0.25 * sim.dx if margin is None else margin)
    m = sim.particle_mass[sel]
    return float(m[inside].sum() / m.sum())


def inside_cavity(cavity, pos, quat, points, margin: float) -> np.ndarray:
    """Which world points lie in a container's cavity (a psag.sim Shape in the container's frame at
    pos, quat), counting those less than ``margin`` outside its surface."""
    return eval_shape_sdf(cavity, np.asarray(points, np.float32).reshape(-1, 3), pos, quat) < margin


def height_extent(z: np.ndarray) -> float:
    """A body's height robust to stray particles: 5th to 95th percentile of its z."""
    lo, hi = np.percentile(z, [5, 95])
    return float(hi - lo)


def height_map(state: ParticleState, body: str, lo, hi, cell: float) -> np.ndarray:
    """Top surface height of a body on an x-y grid over [lo, hi] (NaN where it is absent)."""
    pts = state.x[state.of(body)]
    lo, hi = np.asarray(lo, float)[:2], np.asarray(hi, float)[:2]
    n = np.maximum(np.ceil((hi - lo) / cell).astype(int), 1)
    idx = np.floor((pts[:, :2] - lo) / cell).astype(int)
    ok = np.all((idx >= 0) & (idx < n), axis=1)
    hm = np.full(tuple(n), -np.inf)
    np.maximum.at(hm, (idx[ok, 0], idx[ok, 1]), pts[ok, 2])
    hm[~np.isfinite(hm)] = np.nan
    return hm
