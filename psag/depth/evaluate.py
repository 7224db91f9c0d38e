"""The depth stage scored against the corpus ground truth: before (raw) and after (consistent)."""
from __future__ import annotations

import numpy as np

from psag.perception import metrics
from psag.perception.evaluate import gt_flows, static_mask
from psag.perception.geometry import backproject, project
from psag.perception.groundtruth import GroundTruth


def scale_aligned(depth: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """depth times the one median ratio of the video (the scale a monocular video cannot fix)."""
    return depth * float(np.median(gt / depth))


def frame_log_scale(depth: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per frame log of the median ratio estimate / truth: its spread over frames is scale drift."""
    return np.log(np.median(depth / gt, axis=(1, 2)))


def pose_errors(world_from_camera: np.ndarray, gt: GroundTruth) -> dict:
    """Camera poses relative to frame 0 against the metadata poses: translation (m), rotation (deg),
    and what matters to the geometry: where frame 0's static points land in every frame (px), for
    the estimate and for a camera assumed still (small shakes trade translation for rotation, so the
    reprojection is the well-posed measure)."""
    G = np.linalg.inv(gt.world_from_camera[0]) @ gt.world_from_camera
    E = np.linalg.inv(world_from_camera[0]) @ world_from_camera
    dt = np.linalg.norm(G[:, :3, 3] - E[:, :3, 3], axis=1)
    R = np.einsum("tji,tjk->tik", G[:, :3, :3], E[:, :3, :3])
    ang = np.degrees(np.arccos(np.clip((np.trace(R, axis1=1, axis2=2) - 1) / 2, -1, 1)))
    X = backproject(gt.depth[0], gt.K)[np.isin(gt.instance[0], sorted(gt.static_ids()))]
    X = X[np.random.default_rng(0).permutation(len(X))[:5000]]      # a fixed sample is plenty for a mean

    def land(T):
        Ti = np.linalg.inv(T)
        return project(X @ Ti[:3, :3].T + Ti[:3, 3], gt.K)

    est = [np.linalg.norm(land(E[t]) - land(G[t]), axis=1).mean() for t in range(1, len(G))]
    still = [np.linalg.norm(project(X, gt.K) - land(G[t]), axis=1).mean() for t in range(1, len(G))]
    return {"translation_m": float(dt.mean()), "rotation_deg": float(ang.mean()),
            "true_motion_m": float(np.linalg.norm(G[:, :3, 3], axis=1).mean()),
            "reprojection_px": float(np.mean(est)) if est else 0.0,
            "reprojection_px_still_camera": float(np.mean(still)) if still else 0.0}


def evaluate(raw: np.ndarray, consistent: np.ndarray, world_from_camera: np.ndarray, gt: GroundTruth) -> dict:
    flows = gt_flows(gt)
    static = static_mask(gt)
    out = {}
    for name, d in (("before", raw), ("after", consistent)):
        s = frame_log_scale(d, gt.depth)
        out[name] = {
            "abs_rel": metrics.abs_rel(d, gt.depth), "delta1": metrics.delta1(d, gt.depth),
            "abs_rel_scale_aligned": metrics.abs_rel(scale_aligned(d, gt.depth), gt.depth),
            "abs_rel_dynamic": metrics.abs_rel(d, gt.depth, ~static) if (~static).any() else float("nan"),
            "temporal_consistency": metrics.temporal_consistency(d, gt.depth, gt.world_from_camera, flows, static, gt.K),
            "scale_drift_std": float(s.std()),
        }
    out["poses"] = pose_errors(world_from_camera, gt)
    b, a = out["before"], out["after"]
    out["improvement"] = {"abs_rel": b["abs_rel"] - a["abs_rel"],
                          "temporal_consistency": b["temporal_consistency"] - a["temporal_consistency"]}
    return out
