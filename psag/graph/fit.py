"""Node poses: oriented bounding box (open3d), the retrieved shape sized and oriented to it, ICP refinement.

A rigid node's pose is the pose of its retrieved library shape's category frame in the world: the
shape is scaled per axis to the box extents seen over the video (near the largest seen, since
occlusion only shrinks them: a high quantile over frames, since noise grows them). Its poses over
the clip are fitted jointly (fit_clip): the minimal-volume box seeds every way of laying the shape's
box onto the observed one, each refined by point-to-plane ICP (open3d) of the observed points onto
the shape (the observed side is partial, so correspondences run from the observation to the model)
and scored by its mean residual, once, at the earliest frame that sees nearly most of it; the winner is tracked
through the clip and the track smoothed. A partial view often fits a shape and its upside-down
twin alike (a carton's side walls, a cup seen from the side): where the world's up is known (z-up
worlds), a hypothesis is charged for tipping the category's up axis away from it, so that of fits
within UPRIGHT_TOLERANCE of each other the upright one wins and a clearly better fit still does.
A deformable node's pose is the centroid and principal axes of its points (DESIGN.md).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

SIGN_FLIPS = [np.diag(d) for d in ((1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1))]
CATEGORY_UP = np.array([0.0, 0.0, 1.0])   # every category's canonical frame is z-up as it rests (psag.corpus.objects)
UPRIGHT_TOLERANCE = 0.3   # an upside-down hypothesis is charged this fraction of its residual (sideways: half):
#                           a library shape is not the instance, and on a partial view the mismatch alone makes
#                           the wrong way up fit up to ~25 % better (knife, carton, cup of the ci corpus)
REF_SHARE = 0.9           # the orientation is chosen at the earliest frame seeing this share of the most points


def obb(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre, axes (columns, by decreasing extent, right-handed) and extents of open3d's minimal-volume
    oriented box (the O'Rourke box the paper seeds with; the PCA box only where the points are flat)."""
    pts = o3d.utility.Vector3dVector(points.astype(float))
    try:
        box = o3d.geometry.OrientedBoundingBox.create_from_points_minimal(pts)
    except RuntimeError:        # coplanar points: qhull has no hull
        box = o3d.geometry.OrientedBoundingBox.create_from_points(pts)
    R, ext = np.asarray(box.R).copy(), np.asarray(box.extent).copy()
    order = np.argsort(-ext)
    R, ext = R[:, order], ext[order]
    if np.linalg.det(R) < 0:
        R[:, 2] *= -1
    return np.asarray(box.center).copy(), R, ext


def principal_pose(points: np.ndarray, prev_axes: np.ndarray | None = None):
    """Centroid, axes (right-handed, by decreasing spread, signs kept from `prev_axes`), extents, box lo."""
    c = points.mean(0)
    w, V = np.linalg.eigh(np.cov((points - c).T) + 1e-12 * np.eye(3))
    axes = V[:, np.argsort(-w)]
    ref = prev_axes if prev_axes is not None else None
    for k in range(3):
        if ref is not None:
            if axes[:, k] @ ref[:, k] < 0:
                axes[:, k] *= -1
        elif axes[np.argmax(np.abs(axes[:, k])), k] < 0:
            axes[:, k] *= -1
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    local = (points - c) @ axes
    return c, axes, local.max(0) - local.min(0), local.min(0)


def upright_pose(points: np.ndarray, up: np.ndarray, prev_axes: np.ndarray | None = None):
    """Centroid, axes (z along `up`, x along the points' main spread across it, its sign kept from
    `prev_axes`), extents and box lo: the pose of the support a z-up world is anchored on, whose
    plane is known and whose centre a partial view of its top cannot place better than its points do."""
    c = points.mean(0)
    P = points - c
    flat = P - np.outer(P @ up, up)
    w, V = np.linalg.eigh(np.cov(flat.T) + 1e-12 * np.eye(3))
    x = V[:, int(np.argmax(w))]
    x = x - (x @ up) * up
    x /= np.linalg.norm(x)
    if (prev_axes is not None and x @ prev_axes[:, 0] < 0) or (prev_axes is None and x[np.argmax(np.abs(x))] < 0):
        x = -x
    axes = np.stack([x, np.cross(up, x), up], axis=1)
    local = P @ axes
    return c, axes, local.max(0) - local.min(0), local.min(0)


def icp(observed: np.ndarray, model: np.ndarray, T_init: np.ndarray, max_distance: float, iterations: int):
    """World-from-model pose refining T_init, and the mean residual of observed points to the posed model."""
    src = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(observed.astype(float)))
    dst = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(model.astype(float)))
    # point-to-plane: sampled surfaces slide into place instead of locking onto the sampling grid
    dst.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(12))
    res = o3d.pipelines.registration.registration_icp(
        src, dst, max_distance, np.linalg.inv(T_init),
        o3d.pipelines.registration.TransformationEstimationPointToPlane(),
        o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=iterations))
    T = np.linalg.inv(np.asarray(res.transformation))
    return T, residual(observed, model, T)


def residual(observed: np.ndarray, model: np.ndarray, T: np.ndarray) -> float:
    posed = model @ T[:3, :3].T + T[:3, 3]
    return float(cKDTree(posed).query(observed)[0].mean())


@dataclass
class RigidFit:
    model: np.ndarray             # scaled shape points, category frame
    T: np.ndarray                 # world from category frame
    residual: float


def scaled_model(shape_points: np.ndarray, seen_extents: np.ndarray) -> np.ndarray:
    """The shape scaled along its principal axes so its box extents match the largest seen (bounded to 0.5-2x)."""
    c, A, ext, _ = principal_pose(shape_points)
    s = np.clip(seen_extents / np.maximum(ext, 1e-6), 0.5, 2.0)
    local = (shape_points - c) @ A
    return c + (local * s) @ A.T


def box_candidates(observed: np.ndarray, model: np.ndarray, flips=SIGN_FLIPS) -> list[np.ndarray]:
    """World-from-model poses mapping the model's box axes onto the observed box's, one per flip."""
    c_o, A_o, _ = obb(observed)
    c_m, A_m, _ = obb(model)
    out = []
    for D in flips:
        R = A_o @ D @ A_m.T
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, c_o - R @ c_m
        out.append(T)
    return out


def upright_score(fit: RigidFit, up: np.ndarray | None) -> float:
    """The fit's residual, charged up to UPRIGHT_TOLERANCE of it as its category's up axis tips from `up`."""
    if up is None:
        return fit.residual
    lean = 0.5 * (1.0 - float(fit.T[:3, :3] @ CATEGORY_UP @ up))       # 0 upright, 1 upside down
    return fit.residual * (1.0 + UPRIGHT_TOLERANCE * lean)


def best_icp(observed: np.ndarray, model: np.ndarray, candidates, max_distance: float, iterations: int,
             up: np.ndarray | None = None) -> RigidFit:
    """The candidate whose ICP refinement fits best (with the world's `up`: best upright_score)."""
    best, best_score = None, np.inf
    for T0 in candidates:
        T, r = icp(observed, model, T0, max_distance, iterations)
        fit = RigidFit(model, T, r)
        score = upright_score(fit, up)
        if score < best_score:
            best, best_score = fit, score
    return best


def fit_rigid(observed: np.ndarray, model: np.ndarray, prev: np.ndarray | None, max_distance: float,
              iterations: int) -> RigidFit:
    """Best of the OBB candidates (and the previous pose) after ICP."""
    return best_icp(observed, model, box_candidates(observed, model) + ([prev] if prev is not None else []),
                    max_distance, iterations)


def all_axis_rotations() -> list[np.ndarray]:
    from psag.graph.symmetry import cube_rotations
    return cube_rotations()


def fit_clip(observed: dict[int, np.ndarray], model: np.ndarray, max_distance: float, iterations: int,
             lost_factor: float = 2.0, up: np.ndarray | None = None) -> dict[int, RigidFit]:
    """The pose of one rigid shape over the clip, fitted jointly: the orientation hypothesis is chosen
    once, at the earliest frame that sees nearly the most of it (objects rest upright before they are
    handled: a carton is poured upside down later), among all 24 ways of laying the model's box axes onto
    the observed box's (a partial view can reorder the extents), by ICP residual (upright first among
    near-equal fits where the world's `up` is given); from there the pose
    is tracked frame to frame in both directions (ICP from the neighbour's pose), re-seeded from the
    box hypotheses only where the track's residual grows past `lost_factor` times the reference's;
    finally the track is smoothed over neighbouring frames (a rigid body does not jitter)."""
    frames = sorted(observed)
    most = max(len(observed[t]) for t in frames)
    ref = min(t for t in frames if len(observed[t]) >= REF_SHARE * most)
    fits = {ref: best_icp(observed[ref], model, box_candidates(observed[ref], model, all_axis_rotations()),
                          max_distance, iterations, up)}
    r0 = max(fits[ref].residual, 1e-4)
    i0 = frames.index(ref)
    for order in (frames[i0 + 1:], frames[:i0][::-1]):
        prev = fits[ref].T
        for t in order:
            f = best_icp(observed[t], model, [prev], max_distance, iterations)
            if f.residual > lost_factor * r0:
                f = best_icp(observed[t], model, box_candidates(observed[t], model) + [prev], max_distance, iterations, up)
            fits[t] = f
            prev = f.T
    return smooth_track(fits, observed)


def smooth_track(fits: dict[int, RigidFit], observed: dict[int, np.ndarray], half: int = 1) -> dict[int, RigidFit]:
    """Each pose the mean of its neighbours' within `half` frames, where both sides are seen (a centred
    window: no lag on a steady motion; rotations by the chordal mean, the SVD projection of their
    sum), where that does not fit its points worse."""
    frames = sorted(fits)
    out = {}
    for t in frames:
        window = range(t - half, t + half + 1)
        if not all(u in fits for u in window):
            out[t] = fits[t]
            continue
        near = [fits[u].T for u in window]
        U, _, Vt = np.linalg.svd(sum(T[:3, :3] for T in near))
        R = U @ np.diag([1, 1, np.linalg.det(U @ Vt)]) @ Vt
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, np.mean([T_[:3, 3] for T_ in near], axis=0)
        r = residual(observed[t], fits[t].model, T)
        out[t] = RigidFit(fits[t].model, T, r) if r <= fits[t].residual * 1.1 else fits[t]
    return out
