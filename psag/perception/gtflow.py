"""Ground-truth optical flow from the corpus ground truth, for scoring the flow estimator (EPE).

A pixel of frame t is lifted to the world with the true depth and camera; it moves with its object
(rigid: the node's pose change; material: the displacement of the nearest particle of its instance;
room: not at all) and is projected into frame t+1's true camera. Occlusions are not removed
(the 'all pixels' EPE).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from psag.perception.geometry import backproject, pixel_grid, project
from psag.perception.groundtruth import GroundTruth


def gt_flow(gt: GroundTruth, t: int) -> np.ndarray:
    """(H, W, 2) flow in px from frame t to frame t+1."""
    H, W = gt.depth.shape[1:]
    uv = pixel_grid(H, W)
    Xc = backproject(gt.depth[t], gt.K)                               # (H, W, 3) camera t
    Wt, Wn = gt.world_from_camera[t], gt.world_from_camera[t + 1]
    Xw = Xc @ Wt[:3, :3].T + Wt[:3, 3]
    moved = Xw.copy()
    ids = gt.instance[t]
    for k in np.unique(ids):
        if k == 0:
            continue
        sel = ids == k
        name = gt.names.get(int(k), "")
        pts_id = gt.particle_instance[t] == k
        if pts_id.any():
            P0, P1 = gt.particles[t][pts_id], gt.particles[t + 1][pts_id]
            _, j = cKDTree(P0).query(Xw[sel])
            moved[sel] = Xw[sel] + (P1[j] - P0[j])
            continue
        P = gt.poses.get(name)
        if P is None or np.isnan(P[t, 0, 0]) or np.isnan(P[t + 1, 0, 0]):
            continue
        M = P[t + 1] @ np.linalg.inv(P[t])
        moved[sel] = Xw[sel] @ M[:3, :3].T + M[:3, 3]
    Wi = np.linalg.inv(Wn)
    Xn = moved @ Wi[:3, :3].T + Wi[:3, 3]
    return (project(Xn, gt.K) - uv).astype(np.float32)
