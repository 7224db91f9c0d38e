"""Camera poses from the static background of the video itself, and which tracks move.

Points of a frame (lifted with its depth) and their flow targets in another frame give the camera
motion by PnP with RANSAC (OpenCV), refined on the inliers; the moving objects are RANSAC's
outliers. `keyframe_poses` registers every frame to a keyframe (camera 0 = the world); tracks whose
median residual under the camera motion between consecutive frames exceeds `moving_px` move in that
pair (with the labels that are always dynamic). `initial_poses` is the simpler chain of
frame-to-frame motions (it accumulates drift; kept for comparison and tests).
"""
from __future__ import annotations

import cv2
import numpy as np

from psag.perception.geometry import backproject, project


PNP_POINTS = 3000          # correspondences behind one PnP (a random subset: RANSAC needs few)


def _subset(n: int, k: int = PNP_POINTS) -> np.ndarray:
    return np.random.default_rng(n).permutation(n)[:k] if n > k else np.arange(n)


def _pnp(X: np.ndarray, y: np.ndarray, K: np.ndarray, ransac_px: float) -> np.ndarray | None:
    """cam_b_from_cam_a (4x4) from points X in a and their pixels y in b, or None."""
    if len(X) < 12:
        return None
    keep = _subset(len(X))
    X, y = X[keep], y[keep]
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


def keyframe_poses(depth: np.ndarray, K: np.ndarray, rgb: np.ndarray, instance: np.ndarray, labels: dict[int, str],
                   dynamic_labels, ransac_px: float, preset: str = "medium", min_inliers: float = 0.3) -> np.ndarray:
    """world_from_camera (T, 4, 4), world = camera 0: each frame registered to a keyframe by PnP-RANSAC
    on the flow from the keyframe (no drift accumulates as in a chain of frame-to-frame motions).
    The keyframe moves on to the previous frame when too few flow targets remain inliers."""
    from psag.perception.flow import DisFlow

    T, H, Wd = depth.shape
    always = sorted(k for k, lab in labels.items() if lab in set(dynamic_labels))
    v, u = np.mgrid[0:H, 0:Wd]
    dis = DisFlow(preset)
    W = np.tile(np.eye(4), (T, 1, 1))
    key = 0
    for t in range(1, T):
        for attempt in range(2):
            f = dis(rgb[key], rgb[t])
            y = np.stack([u + f[..., 0], v + f[..., 1]], -1)
            inside = (y[..., 0] >= 0) & (y[..., 0] <= Wd - 1) & (y[..., 1] >= 0) & (y[..., 1] <= H - 1)
            cand = inside & ~np.isin(instance[key], always)
            Xc, yc = backproject(depth[key], K)[cand], y[cand]
            sub = _subset(len(Xc))
            Xc, yc = Xc[sub], yc[sub]
            M = _pnp(Xc, yc, K, ransac_px)
            good = M is not None and np.mean(np.linalg.norm(
                project(Xc @ M[:3, :3].T + M[:3, 3], K) - yc, axis=-1) < ransac_px) >= min_inliers
            if good or key == t - 1 or attempt:
                break
            key = t - 1                       # too little left in common with the keyframe: move it on
        W[t] = W[key] @ np.linalg.inv(M) if M is not None else W[t - 1]
    return W


def moving_tracks(depth: np.ndarray, K: np.ndarray, W: np.ndarray, consecutive, instance: np.ndarray,
                  labels: dict[int, str], dynamic_labels, moving_px: float) -> list[set[int]]:
    """Per consecutive pair t: the tracks whose median flow residual under the camera motion exceeds moving_px."""
    always = {k for k, lab in labels.items() if lab in set(dynamic_labels)}
    H, Wd = depth.shape[1:]
    v, u = np.mgrid[0:H, 0:Wd]
    out = []
    for pf in consecutive:
        t = pf.i
        M = np.linalg.inv(W[t + 1]) @ W[t]
        X = backproject(depth[t], K)
        y = np.stack([u + pf.fwd[..., 0], v + pf.fwd[..., 1]], -1)
        resid = np.linalg.norm(project(X @ M[:3, :3].T + M[:3, 3], K) - y, axis=-1)
        moved = set(always)
        for k in labels:
            sel = pf.valid & (instance[t] == k)
            if sel.sum() >= 3 and np.median(resid[sel]) > moving_px:
                moved.add(k)
        out.append(moved)
    return out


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
