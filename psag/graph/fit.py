"""Node poses: oriented bounding box (open3d), the retrieved shape sized and oriented to it, ICP refinement.

A rigid node's pose is the pose of its retrieved library shape's category frame in the world: the
shape is scaled per axis to the box extents seen over the video (near the largest seen, since
occlusion only shrinks them: a high quantile over frames, since noise grows them). Its poses over
the clip are fitted jointly (fit_clip): the minimal-volume box seeds every way of laying the shape's
box onto the observed one, each refined by point-to-plane ICP (open3d) of the observed points onto
the shape (the observed side is partial, so correspondences run from the observation to the model)
and scored by its mean residual, once, at the earliest frame that sees nearly most of it. A partial
view often fits a shape and its upside-down twin alike (a carton's side walls, a cup seen from the
side): where the world's up is known (z-up worlds), a hypothesis is charged for tipping the
category's up axis away from it, so that of fits within UPRIGHT_TOLERANCE of each other the upright
one wins and a clearly better fit still does. Objects rest upright before they are handled, so this
prior holds at that reference frame only.
From there the pose is tracked through the clip jointly, by dynamic programming over per-frame
hypotheses (`track`): ICP from the previous frame's best poses, from a constant-velocity prediction,
and from every way of laying the model's box onto the frame's box; a path's cost is its residuals
(relative to the reference's) plus its turns, and no step
may turn faster than a handled object does (MAX_TURN_DEG_PER_S) unless no hypothesis lies within
that reach. A carton tipped mid-pour fits its
upside-down twin better than itself (the library shape is not the instance); that twin is a
half-turn away and out of reach, so the track pours with the carton. The track is smoothed last.
The frame's residual is not all the video tells: a rigid node's model may carry anchors, points of
its frame that touch something seen (`anchor_cost`): its grasp point (the handle) is where the
touching hand is, and a tool's working point (its category origin: the knife's edge centre, the
carton's pouring lip, psag.corpus.objects) is where it touches the object it acts on. They choose the
way a carton tips (the water leaves at its lip) and the ends of an elongated tool, whose box does not
tell them apart (the knife's blade and handle fit either way round, its edge and its back alike):
the track's twin under a half-turn of the box (`end_swap`) is taken where its anchors lie clearly
nearer and it fits about as well.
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
MAX_TURN_DEG_PER_S = 600.0  # a handled object turns at most this fast (the ci pour peaks near 300 deg/s) ...
MIN_TURN_DEG = 20.0       # ... and by at least this much between two frames that see it
TURN_COST = 0.5           # a turn by the whole allowed step costs this much residual (in units of the reference's)
SEED_ITERATIONS = 15      # ICP iterations of a frame's box hypotheses (a chosen one is refined in full)
PROPAGATE = 3             # a frame's lowest-cost poses seed the next frame's ICP
SAME_DEG, SAME_M = 3.0, 0.003   # hypotheses this close (up to the model's symmetry) are one
ANCHOR_WEIGHT = 1.0       # an anchor a whole model length from what it touches costs this much residual (units of the reference's)
ANCHOR_GAIN = 0.1         # a twin of the track is taken only if its anchors cost this share less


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


def scaling(shape_points: np.ndarray, seen_extents: np.ndarray):
    """The map scaling the shape's frame along its principal axes so its box extents match the largest
    seen (bounded to 0.5-2x): applied to the shape's points (scaled_model) and to points of its frame
    (its grasp point)."""
    c, A, ext, _ = principal_pose(shape_points)
    s = np.clip(seen_extents / np.maximum(ext, 1e-6), 0.5, 2.0)
    return lambda p: c + (((np.asarray(p, float) - c) @ A) * s) @ A.T


def scaled_model(shape_points: np.ndarray, seen_extents: np.ndarray) -> np.ndarray:
    """The shape scaled along its principal axes so its box extents match the largest seen (bounded to 0.5-2x)."""
    return scaling(shape_points, seen_extents)(shape_points)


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


def turn_deg(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """How far a pose turns from Rb to Ra (the geodesic angle, deg). Not up to the model's symmetry: a
    turn that maps the model onto itself is reached by tracking anyway, and a coarse sampling of an
    open carton takes its upside-down twin for a symmetry."""
    return float(np.degrees(np.arccos(np.clip((np.trace(Rb.T @ Ra) - 1) / 2, -1, 1))))


@dataclass
class _State:
    frame: int
    fit: RigidFit
    cost: float
    back: "_State | None"


def _distinct(fits: list[RigidFit]) -> list[RigidFit]:
    """The fits without near-duplicates (the better of two kept), best first."""
    out: list[RigidFit] = []
    for f in sorted(fits, key=lambda f: f.residual):
        if not any(np.linalg.norm(f.T[:3, 3] - g.T[:3, 3]) < SAME_M and turn_deg(f.T[:3, :3], g.T[:3, :3]) < SAME_DEG
                   for g in out):
            out.append(f)
    return out


Anchors = list[tuple[np.ndarray, dict[int, np.ndarray]]]   # (model-frame point, frame -> world points it touches)


def anchor_cost(T: np.ndarray, t: int, anchors: Anchors | None, length: float) -> float:
    """ANCHOR_WEIGHT times, per anchor whose points frame t has, the distance from the posed model point
    to them in units of the model's length (at most 1)."""
    if not anchors:
        return 0.0
    out = 0.0
    for point, where in anchors:
        if t in where:
            d = float(cKDTree(where[t]).query(T[:3, :3] @ point + T[:3, 3])[0])
            out += min(d / length, 1.0)
    return ANCHOR_WEIGHT * out


def track(order: list[int], observed: dict[int, np.ndarray], model: np.ndarray, start: RigidFit, r0: float,
          times: dict[int, float] | None, max_distance: float, iterations: int,
          anchors: Anchors | None = None) -> dict[int, RigidFit]:
    """The least-cost pose path over the frames `order` from `start` (the fit at order[0]), by dynamic
    programming over each frame's hypotheses (module docstring; `anchors`: anchor_cost)."""
    length = float(np.max(model.max(0) - model.min(0)))
    layers = [[_State(order[0], start, 0.0, None)]]
    for k in range(1, len(order)):
        t, prev = order[k], layers[-1]
        dt = abs(times[t] - times[order[k - 1]]) if times else abs(t - order[k - 1]) / 15.0
        cap = float(np.clip(MAX_TURN_DEG_PER_S * dt, MIN_TURN_DEG, 180.0))
        ranked = sorted(prev, key=lambda s: s.cost)
        seeds = [s.fit.T for s in ranked[:PROPAGATE]]
        best = ranked[0]
        if best.back is not None:        # constant velocity: the last step once more
            seeds.append(best.fit.T @ np.linalg.inv(best.back.fit.T) @ best.fit.T)
        cands = [RigidFit(model, *icp(observed[t], model, T0, max_distance, iterations)) for T0 in seeds]
        cands += [RigidFit(model, *icp(observed[t], model, T0, max_distance, SEED_ITERATIONS))
                  for T0 in box_candidates(observed[t], model, all_axis_rotations())]
        layer, beyond = [], []
        for c in _distinct(cands):
            u = c.residual / r0 + anchor_cost(c.T, t, anchors, length)
            steps = [(s.cost + u + TURN_COST * a / cap, s, a) for s in prev for a in (turn_deg(c.T[:3, :3], s.fit.T[:3, :3]),)]
            reach = [x for x in steps if x[2] <= cap]
            if reach:
                cost, s, _ = min(reach, key=lambda x: x[0])
                layer.append(_State(t, c, cost, s))
            else:
                cost, s, _ = min(steps, key=lambda x: x[0])
                beyond.append(_State(t, c, cost, s))
        if not layer:                   # nothing within reach: poses beyond it, at the cost of their turn
            layer = beyond
        layers.append(layer)
    s, out = min(layers[-1], key=lambda s: s.cost), {}
    while s is not None:
        out[s.frame] = s.fit
        s = s.back
    return out


def _half_turn(axis: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """The half-turn about `axis` through `centre` (model frame)."""
    a = axis / np.linalg.norm(axis)
    H = np.eye(4)
    H[:3, :3] = 2 * np.outer(a, a) - np.eye(3)
    H[:3, 3] = centre - H[:3, :3] @ centre
    return H


def end_swap(fits: dict[int, RigidFit], observed: dict[int, np.ndarray], model: np.ndarray, r0: float,
             anchors: Anchors | None, max_distance: float, iterations: int) -> dict[int, RigidFit]:
    """The track, or the twin of it that one of the model box's half-turns (about its frame axes through
    its box centre) gives, where the anchors say so: the twin whose anchors lie nearest what they touch,
    if nearer than the track's by ANCHOR_GAIN of theirs and its residuals stay within UPRIGHT_TOLERANCE
    of the track's (a box fits its twins alike: what tells the knife's ends and its edge from its back
    is where the hand holds it and where it cuts)."""
    if not anchors or not any(where for _, where in anchors):
        return fits
    lo, hi = model.min(0), model.max(0)
    length = float(np.max(hi - lo))
    anchored = lambda fs: sum(anchor_cost(f.T, t, anchors, length) for t, f in fs.items())
    fitted = lambda fs: sum(f.residual / r0 for f in fs.values())
    a0, r_0 = anchored(fits), fitted(fits)
    best, best_a = fits, a0 * (1 - ANCHOR_GAIN)
    for axis in np.eye(3):
        H = _half_turn(axis, (lo + hi) / 2)
        twin = {}
        for t, f in fits.items():
            T, r = icp(observed[t], model, f.T @ H, max_distance, iterations)
            twin[t] = RigidFit(model, T, r)
        a = anchored(twin)
        if a < best_a and fitted(twin) <= (1 + UPRIGHT_TOLERANCE) * max(r_0, len(fits)):   # at least r0 a frame
            best, best_a = twin, a
    return best


def fit_clip(observed: dict[int, np.ndarray], model: np.ndarray, max_distance: float, iterations: int,
             up: np.ndarray | None = None, times: dict[int, float] | None = None,
             anchors: Anchors | None = None) -> dict[int, RigidFit]:
    """The pose of one rigid shape over the clip, fitted jointly (module docstring): the orientation
    hypothesis is chosen once, at the earliest frame that sees nearly the most of it (objects rest
    upright before they are handled: a carton is poured upside down later), among all 24 ways of
    laying the model's box axes onto the observed box's (a partial view can reorder the extents), by ICP
    residual (upright first among near-equal fits where the world's `up` is given); from there the
    pose is tracked in both directions (`track`; `times`: frame -> s, for how far a step may turn),
    turned over where the anchors say so (`end_swap`; `anchors`: model points and, per frame,
    the world points they touch: its grasp and the hand, a tool's working point and its object), and
    smoothed over neighbouring frames (a rigid body does not jitter)."""
    frames = sorted(observed)
    most = max(len(observed[t]) for t in frames)
    ref = min(t for t in frames if len(observed[t]) >= REF_SHARE * most)
    start = best_icp(observed[ref], model, box_candidates(observed[ref], model, all_axis_rotations()),
                     max_distance, iterations, up)
    r0 = max(start.residual, 1e-4)
    i0 = frames.index(ref)
    fits = {}
    for order in (frames[i0:], frames[:i0 + 1][::-1]):
        fits.update(track(order, observed, model, start, r0, times, max_distance, iterations, anchors))
    fits = end_swap(fits, observed, model, r0, anchors, max_distance, iterations)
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
