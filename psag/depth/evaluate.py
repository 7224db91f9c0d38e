"""The depth stage scored against the corpus ground truth: before (raw) and after (consistent)."""
from __future__ import annotations

import numpy as np

from psag.perception import metrics
from psag.perception.evaluate import gt_flows, static_mask
from psag.perception.groundtruth import GroundTruth


def scale_aligned(depth: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """depth times the one median ratio of the video (the scale a monocular video cannot fix)."""
    return depth * float(np.median(gt / depth))


def frame_log_scale(depth: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per frame log of the median ratio estimate / truth: its spread over frames is scale drift."""
    return np.log(np.median(depth / gt, axis=(1, 2)))


def pose_errors(world_from_camera: np.ndarray, gt_world_from_camera: np.ndarray) -> dict:
    """Camera poses relative to frame 0 against the metadata poses: translation (m) and rotation (deg)."""
    G = np.linalg.inv(gt_world_from_camera[0]) @ gt_world_from_camera
    E = np.linalg.inv(world_from_camera[0]) @ world_from_camera
    dt = np.linalg.norm(G[:, :3, 3] - E[:, :3, 3], axis=1)
    R = np.einsum("tji,tjk->tik", G[:, :3, :3], E[:, :3, :3])
    ang = np.degrees(np.arccos(np.clip((np.trace(R, axis1=1, axis2=2) - 1) / 2, -1, 1)))
    return {"translation_m": float(dt.mean()), "rotation_deg": float(ang.mean()),
            "true_motion_m": float(np.linalg.norm(G[:, :3, 3], axis=1).mean())}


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
    out["poses"] = pose_errors(world_from_camera, gt.world_from_camera)
    b, a = out["before"], out["after"]
    out["improvement"] = {"abs_rel": b["abs_rel"] - a["abs_rel"],
                          "temporal_consistency": b["temporal_consistency"] - a["temporal_consistency"]}
    return out
