"""Camera poses from the static background of the video itself, and which tracks move.

For consecutive frames, the points of frame t (lifted with its depth) and their flow targets in
frame t+1 give the camera motion by PnP with RANSAC (OpenCV), refined on the inliers; tracks whose
median residual under that motion exceeds `moving_px` move in that pair (with the labels that are
always dynamic). The chain of motions gives world_from_camera with the world = camera 0's frame.
"""
from __future__ import annotations

import cv2
import numpy as np

from psag.perception.geometry import backproject, project


def _pnp(X: np.ndarray, y: np.ndarray, K: np.ndarray, ransac_px: float) -> np.ndarray | None:
    """cam_b_from_cam_a (4x4) from points X in a and their pixels y in b, or None."""
    if len(X) < 12:
        return None
    ok, rvec, tvec, inliers = cv2.solvePnPRansac(X.astype(np.float64), y.astype(np.float64), K, None,
                                                 reprojectionError=ransac_px, iterationsCount=200,
                                                 confidence=0.999, flags=cv2.SOLVEPNP_EPNP)
    if not ok or inliers is None or len(inliers) < 6:
        return None
    idx = inliers[:, 0]
    rvec, tvec = cv2.solvePnPRefineLM(X[idx].astype(np.float64), y[idx].astype(np.float64), K, None, rvec, tvec)
    M = np.eye(4)
    M[:3, :3] = cv2.Rodrigues(rvec)[0]
    M[:3, 3] = tvec[:, 0]
    return M


def initial_poses(depth: np.ndarray, K: np.ndarray, consecutive, instance: np.ndarray, labels: dict[int, str],
                  dynamic_labels, moving_px: float, ransac_px: float):
    """world_from_camera (T, 4, 4) and, per consecutive pair t, the set of moving track ids."""
    T = depth.shape[0]
    always = {k for k, lab in labels.items() if lab in set(dynamic_labels)}
    W = np.tile(np.eye(4), (T, 1, 1))
    moving: list[set[int]] = []
    for pf in consecutive:
        t = pf.i
        H, Wd = depth.shape[1:]
        v, u = np.mgrid[0:H, 0:Wd]
        X = backproject(depth[t], K)
        y = np.stack([u + pf.fwd[..., 0], v + pf.fwd[..., 1]], -1)
        cand = pf.valid & ~np.isin(instance[t], sorted(always))
        M = _pnp(X[cand], y[cand], K, ransac_px)
        if M is None:
            M = np.eye(4)   # too little static texture: assume the camera held still for this pair
        W[t + 1] = W[t] @ np.linalg.inv(M)
        resid = np.linalg.norm(project(X @ M[:3, :3].T + M[:3, 3], K) - y, axis=-1)
        moved = set(always)
        for k in labels:
            sel = pf.valid & (instance[t] == k)
            if sel.sum() >= 3 and np.median(resid[sel]) > moving_px:
                moved.add(k)
        moving.append(moved)
    return W, moving
