"""Report pictures: perception per video (RGB, depth, tracks, flow) and colour helpers."""
from __future__ import annotations

import pathlib

import cv2
import numpy as np

from psag.contracts import atomic_path


def flow_rgb(flow: np.ndarray, max_px: float | None = None) -> np.ndarray:
    """Flow as colour: hue = direction, brightness = magnitude (up to max_px)."""
    mag, ang = cv2.cartToPolar(flow[..., 0].astype(np.float32), flow[..., 1].astype(np.float32))
    top = max_px or max(float(np.percentile(mag, 99)), 1e-3)
    hsv = np.zeros((*flow.shape[:2], 3), np.uint8)
    hsv[..., 0] = (ang * 90 / np.pi).astype(np.uint8)
    hsv[..., 1] = 255
    hsv[..., 2] = np.clip(mag / top * 255, 0, 255).astype(np.uint8)
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)


def instance_rgb(ids: np.ndarray) -> np.ndarray:
    rng = np.random.default_rng(7)
    lut = rng.integers(40, 255, size=(int(ids.max()) + 1 if ids.size else 1, 3)).astype(np.uint8)
    lut[0] = 0
    return lut[ids]


def save_figure(fig, path: pathlib.Path) -> pathlib.Path:
    path = pathlib.Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=80)
    import matplotlib.pyplot as plt
    plt.close(fig)
    return path


def percept_figure(p, gt, n_frames: int, path: pathlib.Path) -> pathlib.Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    T = len(p.video.frames)
    frames = np.unique(np.linspace(0, T - 2, n_frames).round().astype(int))
    cols = ["RGB", "true depth", f"depth ({p.backend})", "tracks", "DIS flow t->t+1", "true instances"]
    if gt is None:
        cols = [c for c in cols if not c.startswith("true")]
    lo, hi = (np.percentile(gt.depth, 1), np.percentile(gt.depth, 99)) if gt is not None else \
        (np.percentile(p.depth, 1), np.percentile(p.depth, 99))
    fig, axes = plt.subplots(len(frames), len(cols), figsize=(2.4 * len(cols), 1.9 * len(frames) + 0.4), squeeze=False)
    for r, t in enumerate(frames):
        panels = {"RGB": p.video.frames[t], f"depth ({p.backend})": p.depth[t], "tracks": instance_rgb(p.tracks.instance[t]),
                  "DIS flow t->t+1": flow_rgb(p.flow_fwd[t])}
        if gt is not None:
            panels["true depth"] = gt.depth[t]
            panels["true instances"] = instance_rgb(gt.instance[t])
        for c, name in enumerate(cols):
            ax = axes[r, c]
            img = panels[name]
            ax.imshow(img, cmap="turbo", vmin=lo, vmax=hi) if img.ndim == 2 else ax.imshow(img)
            ax.set_xticks([]), ax.set_yticks([])
            if r == 0:
                ax.set_title(name, fontsize=8)
            if c == 0:
                ax.set_ylabel(f"frame {t}", fontsize=8)
        ax = axes[r, cols.index("tracks")]
        for k, label in p.tracks.labels.items():
            ys, xs = np.nonzero(p.tracks.instance[t] == k)
            if len(xs):
                ax.text(xs.mean(), ys.mean(), f"{k}:{label}", fontsize=5, color="white", ha="center")
    fig.suptitle(f"perceive {p.video.video_id} (backend {p.backend}): depth colour range {lo:.2f}-{hi:.2f} m", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)
