"""Rotational symmetries of a shape and the orientation error that knows them.

A box's orientation is defined only up to the half-turns that map it onto itself, a cylinder's up to
any turn about its axis (and a half-turn across it): an orientation error that ignores this charges
an estimate for what no observation can tell. `symmetries` finds them from two independent surface
samplings of the shape in its own frame: the turns about its frame axes (the 24 rotations of the
cube) that map the first onto the second as closely as the unturned first lies on the second (its
sampling noise, within a factor), and the frame axes about which any turn does (tested at two
angles that divide no full turn). `symmetric_angle_deg` is the geodesic angle to the
nearest symmetric copy of the true orientation; about a continuous axis the best turn is closed form.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation


def cube_rotations() -> list[np.ndarray]:
    """The 24 proper rotations mapping the coordinate axes onto themselves (signed permutations, det +1)."""
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            R = np.zeros((3, 3))
            R[list(perm), range(3)] = signs
            if np.linalg.det(R) > 0:
                out.append(R)
    return out


@dataclass(frozen=True)
class Symmetry:
    discrete: tuple[np.ndarray, ...]      # rotations S with shape(S x) = shape(x), identity first
    axis: np.ndarray | None = None        # frame axis of a continuous symmetry (unit), if any

    @property
    def kind(self) -> str:
        return "continuous" if self.axis is not None else f"{len(self.discrete)}-fold"


NONE = Symmetry((np.eye(3),))


def _self_distance(points: np.ndarray, tree: cKDTree, R: np.ndarray, centre: np.ndarray) -> float:
    """Mean distance of the turned surface (about `centre`) to the surface."""
    return float(tree.query((points - centre) @ R.T + centre)[0].mean())


def symmetries(points: np.ndarray, resampled: np.ndarray, factor: float = 1.5) -> Symmetry:
    """The rotational symmetries of the surface sampled by `points` and, independently, by `resampled`
    (its own frame, turns about its centroid): the turns that take `points` within `factor` times
    their unturned mean distance to `resampled`."""
    points = np.asarray(points, float)
    tree = cKDTree(np.asarray(resampled, float))
    centre = points.mean(0)
    tolerance = factor * _self_distance(points, tree, np.eye(3), centre)
    kept = [R for R in cube_rotations() if _self_distance(points, tree, R, centre) <= tolerance]
    kept.sort(key=lambda R: -np.trace(R))          # identity first, then a fixed order
    axis = None
    for k in range(3):
        e = np.eye(3)[k]
        if all(_self_distance(points, tree, Rotation.from_rotvec(e * np.radians(a)).as_matrix(), centre) <= tolerance
               for a in (37.0, 101.0)):
            axis = e
            break
    return Symmetry(tuple(kept), axis)


def _angle(c: float) -> float:
    return float(np.degrees(np.arccos(np.clip((c - 1) / 2, -1, 1))))


def best_turn_trace(M: np.ndarray, axis: np.ndarray) -> float:
    """max over theta of trace(Rot(axis, theta)^T M): a^T M a + hypot(tr M - a^T M a, tr([a]x^T M))."""
    a = axis
    ax = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    along = float(a @ M @ a)
    return along + float(np.hypot(np.trace(M) - along, np.trace(ax.T @ M)))


def symmetric_angle_deg(R_est: np.ndarray, R_true: np.ndarray, sym: Symmetry = NONE) -> float:
    """Geodesic angle (deg) between R_est and the nearest R_true S, S a symmetry of the true shape."""
    M = R_true.T @ R_est
    best = 180.0
    for S in sym.discrete:
        Ms = M @ S.T                # trace((R_true Rot S)^T R_est) = trace(Rot^T M S^T)
        c = best_turn_trace(Ms, sym.axis) if sym.axis is not None else float(np.trace(Ms))
        best = min(best, _angle(c))
    return best
