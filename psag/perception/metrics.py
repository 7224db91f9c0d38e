"""Scores against the ground truth: depth AbsRel and delta<1.25, temporal consistency, flow EPE,
mask IoU of tracks against ground-truth instances. Pure numpy; shared by `perceive` and `depth`."""
from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from psag.perception.flow import warp
from psag.perception.geometry import backproject, pixel_grid, project


def abs_rel(pred: np.ndarray, gt: np.ndarray, valid: np.ndarray | None = None) -> float:
    v = (gt > 0) if valid is None else valid & (gt > 0)
    return float(np.mean(np.abs(pred[v] - gt[v]) / gt[v]))


def delta1(pred: np.ndarray, gt: np.ndarray, valid: np.ndarray | None = None, thr: float = 1.25) -> float:
    v = (gt > 0) if valid is None else valid & (gt > 0)
    r = np.maximum(pred[v] / gt[v], gt[v] / np.maximum(pred[v], 1e-9))
    return float(np.mean(r < thr))


def epe(flow: np.ndarray, gt_flow: np.ndarray, valid: np.ndarray | None = None) -> float:
    e = np.linalg.norm(flow - gt_flow, axis=-1)
    return float(e.mean() if valid is None else e[valid].mean())


def temporal_consistency(depth: np.ndarray, gt_depth: np.ndarray, world_from_camera: np.ndarray,
                         gt_flows: np.ndarray, static: np.ndarray, K: np.ndarray) -> float:
    """Mean relative disagreement of consecutive depth maps on static points tracked by the true flow.

    A static pixel x of frame t is lifted with the estimated depth D_t and moved into frame t+1 with the
    true camera motion; its depth there is compared with D_{t+1} at x + flow_gt(x), relative to the true
    depth. Zero for ground-truth depth (up to interpolation); a depth map that drifts frame to frame is
    penalized even when each frame alone is accurate up to scale.
    """
    H, W = depth.shape[1:]
    uv = pixel_grid(H, W)
    errs = []
    for t in range(len(depth) - 1):
        M = np.linalg.inv(world_from_camera[t + 1]) @ world_from_camera[t]
        X = backproject(depth[t], K) @ M[:3, :3].T + M[:3, 3]
        target = uv + gt_flows[t]
        inside = ((target[..., 0] >= 0) & (target[..., 0] <= W - 1) & (target[..., 1] >= 0) & (target[..., 1] <= H - 1))
        sel = static[t] & inside & warp(static[t + 1], gt_flows[t], nearest=True)
        if not sel.any():
            continue
        d_next = warp(depth[t + 1], gt_flows[t])
        z_true = warp(gt_depth[t + 1], gt_flows[t])
        errs.append(np.abs(X[..., 2] - d_next)[sel] / z_true[sel])
    return float(np.concatenate(errs).mean()) if errs else float("nan")


def match_instances(pred: np.ndarray, gt: np.ndarray, gt_ids) -> dict[int, tuple[int | None, float]]:
    """Each ground-truth id -> (the track matched to it one-to-one over the video, the video's IoU)."""
    gt_ids = list(gt_ids)
    tracks = [int(k) for k in np.unique(pred) if k]
    inter = np.zeros((len(gt_ids), len(tracks)))
    union = np.zeros_like(inter)
    area_g = np.array([(gt == g).sum() for g in gt_ids], float)
    area_p = np.array([(pred == p).sum() for p in tracks], float)
    for i, g in enumerate(gt_ids):
        gm = gt == g
        for j, p in enumerate(tracks):
            inter[i, j] = np.logical_and(gm, pred == p).sum()
    union = area_g[:, None] + area_p[None, :] - inter
    score = np.divide(inter, union, out=np.zeros_like(inter), where=union > 0)
    out = {g: (None, 0.0) for g in gt_ids}
    if score.size:
        for i, j in zip(*linear_sum_assignment(-score)):
            if score[i, j] > 0:
                out[gt_ids[i]] = (tracks[j], float(score[i, j]))
    return out


def reprojection_of(depth: np.ndarray, K: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Pixels of frame j where the points of a depth map of frame i land, with M = cam_j_from_cam_i."""
    X = backproject(depth, K) @ M[:3, :3].T + M[:3, 3]
    return project(X, K)
