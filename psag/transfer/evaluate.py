"""Transfer against the cell's ground truth (evaluation only: reads CellView.ground_truth()).

Calibration: each camera's estimated pose against the true one (mm, deg).
Objects: every true object the cell shows (the table, which segmentation removes, and objects
hidden inside others aside) is matched to the fitted object whose box centre is nearest (within
`match_m`); both are compared as oriented boxes from their surface points (the true mesh, the
fitted model posed: a deformable's is its trimmed cluster with its base): box-centre distance, per-axis size error
(the largest over the axes, and their mean: a 15 mm board's thickness is within the sensor's noise), and
an orientation error that honours the box's symmetries: axes whose true extents are within
`round_tol` of each other form a symmetric pair (only the third axis counts), a body round in all
three has no orientation, and axis signs never count.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from psag.corpus.cell import CellTruth
from psag.corpus.scene import SceneSpec, build_objects
from psag.graph.fit import principal_pose
from psag.shapes.library import sample_surface
from psag.transfer.calibration import pose_error
from psag.transfer.scene_model import SceneModel

SKIP = ("table",)          # removed as the support plane


def box_of(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Box centre, axes (columns, by decreasing extent) and extents of points along their principal axes."""
    c, A, ext, lo = principal_pose(points)
    return c + A @ (lo + ext / 2), A, ext


def axis_angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(abs(a @ b), 0, 1))))


def orientation_error_deg(A_est: np.ndarray, A_true: np.ndarray, ext_true: np.ndarray, round_tol: float) -> float | None:
    close = [abs(ext_true[i] - ext_true[j]) <= round_tol * max(ext_true[i], ext_true[j]) for i, j in ((0, 1), (1, 2), (0, 2))]
    if all(close) or (close[0] and close[1]):
        return None
    if close[0]:
        return axis_angle_deg(A_est[:, 2], A_true[:, 2])
    if close[1]:
        return axis_angle_deg(A_est[:, 0], A_true[:, 0])
    if close[2]:
        return axis_angle_deg(A_est[:, 1], A_true[:, 1])
    best = np.inf
    for d in ((1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1)):
        R = (A_est * np.asarray(d)).T @ A_true
        best = min(best, np.degrees(np.linalg.norm(Rotation.from_matrix(R).as_rotvec())))
    return float(best)


def calibration_errors(poses: dict, truth: CellTruth) -> dict:
    out = {}
    for c in range(len(truth.world_from_camera)):
        if c not in poses:
            out[str(c)] = {"calibrated": False}
            continue
        mm, deg = pose_error(poses[c].world_from_camera, truth.world_from_camera[c])
        out[str(c)] = {"calibrated": True, "position_mm": round(mm, 3), "rotation_deg": round(deg, 4),
                       "tags": poses[c].tags, "reprojection_rms_px": round(poses[c].rms_px, 4)}
    return out


def true_surfaces(spec: SceneSpec, seed: int, truth: CellTruth, n: int = 3000) -> dict[str, np.ndarray]:
    geometry = build_objects(spec, seed)
    out = {}
    for name, o in truth.objects.items():
        if name in SKIP or name not in geometry:
            continue
        pts, _ = sample_surface(geometry[name].mesh, n, seed)
        T = np.asarray(o["world_from_object"], float)
        out[name] = pts @ T[:3, :3].T + T[:3, 3]
    return out


def _hidden(name: str, spec: SceneSpec) -> bool:
    """Objects inside a material body (the avocado's pit) are never seen."""
    return any(name in o.exclude for o in spec.objects)


def object_errors(model: SceneModel, spec: SceneSpec, seed: int, truth: CellTruth, match_m: float = 0.05,
                  round_tol: float = 0.12) -> dict:
    surfaces = true_surfaces(spec, seed, truth)
    fitted = []
    for o in model.objects:
        pts = o.model @ o.T[:3, :3].T + o.T[:3, 3]
        fitted.append((o, box_of(pts)))
    out = {}
    for name, pts in sorted(surfaces.items()):
        if _hidden(name, spec):
            continue
        c, A, ext = box_of(pts)
        best = min(fitted, key=lambda f: np.linalg.norm(f[1][0] - c), default=None)
        if best is None or np.linalg.norm(best[1][0] - c) > match_m:
            out[name] = {"found": False, "kind": truth.objects[name]["kind"]}
            continue
        o, (ce, Ae, ee) = best
        rot = orientation_error_deg(Ae, A, ext, round_tol)
        rel = np.abs(np.sort(ee) - np.sort(ext)) / np.sort(ext)      # per axis, extents matched by size
        out[name] = {"found": True, "kind": truth.objects[name]["kind"], "fitted": o.id, "category": o.category,
                     "category_correct": o.category == truth.objects[name]["kind"],
                     "position_mm": round(float(np.linalg.norm(ce - c)) * 1e3, 2),
                     "rotation_deg": None if rot is None else round(rot, 2),
                     "size_error": round(float(np.max(rel)), 4), "size_error_mean": round(float(np.mean(rel)), 4),
                     "true_extents_m": np.round(ext, 4).tolist(), "fitted_extents_m": np.round(ee, 4).tolist()}
    return out
