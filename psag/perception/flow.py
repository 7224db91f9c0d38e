"""Optical flow by OpenCV's DIS (every backend), warping by flow, and forward-backward consistency."""
from __future__ import annotations

import cv2
import numpy as np
from tqdm import tqdm

PRESETS = {"ultrafast": cv2.DISOPTICAL_FLOW_PRESET_ULTRAFAST, "fast": cv2.DISOPTICAL_FLOW_PRESET_FAST,
           "medium": cv2.DISOPTICAL_FLOW_PRESET_MEDIUM}


def _gray(rgb: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2GRAY)


class DisFlow:
    """Dense flow (H, W, 2) in px from image a to image b: a(x) ~ b(x + flow(x))."""

    def __init__(self, preset: str = "medium"):
        self.dis = cv2.DISOpticalFlow_create(PRESETS[preset])

    def __call__(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return self.dis.calc(_gray(a), _gray(b), None).astype(np.float32)


def warp(image: np.ndarray, flow: np.ndarray, nearest: bool = False) -> np.ndarray:
    """image sampled at x + flow(x) (backward warping); outside the image gives 0."""
    H, W = flow.shape[:2]
    v, u = np.mgrid[0:H, 0:W].astype(np.float32)
    src = image.astype(np.float32) if image.dtype == bool else image
    out = cv2.remap(src, u + flow[..., 0], v + flow[..., 1],
                    cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    return out > 0.5 if image.dtype == bool else out


def fb_consistent(fwd: np.ndarray, bwd: np.ndarray, threshold_px: float) -> np.ndarray:
    """Pixels of the first image whose forward flow is undone by the backward flow (and stay inside)."""
    H, W = fwd.shape[:2]
    back = warp(bwd, fwd)
    err = np.linalg.norm(fwd + back, axis=-1)
    v, u = np.mgrid[0:H, 0:W]
    inside = ((u + fwd[..., 0] >= 0) & (u + fwd[..., 0] <= W - 1) & (v + fwd[..., 1] >= 0) & (v + fwd[..., 1] <= H - 1))
    return (err < threshold_px) & inside


def video_flows(frames, preset: str = "medium", progress: bool = True, desc: str = "flow"):
    """Forward (t -> t+1) and backward (t+1 -> t) flow of consecutive frames, each (T-1, H, W, 2)."""
    dis = DisFlow(preset)
    fwd, bwd = [], []
    for t in tqdm(range(len(frames) - 1), desc=desc, disable=not progress, leave=False):
        fwd.append(dis(frames[t], frames[t + 1]))
        bwd.append(dis(frames[t + 1], frames[t]))
    H, W = frames[0].shape[:2]
    empty = np.zeros((0, H, W, 2), np.float32)
    return (np.stack(fwd) if fwd else empty), (np.stack(bwd) if bwd else empty)
