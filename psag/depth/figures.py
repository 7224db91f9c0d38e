"""Report picture of the depth stage: depth before/after with their errors, and per-frame scale."""
from __future__ import annotations

import pathlib

import numpy as np

from psag.perception.figures import save_figure


def depth_figure(video_id: str, rgb, raw, consistent, gt_depth, n_frames: int, path: pathlib.Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from psag.depth.evaluate import frame_log_scale

    T = len(raw)
    frames = np.unique(np.linspace(0, T - 1, n_frames).round().astype(int))
    ref = gt_depth if gt_depth is not None else raw
    lo, hi = np.percentile(ref, 1), np.percentile(ref, 99)
    cols = ["RGB", "true depth", "raw depth", "consistent depth", "|raw - true| / true", "|consistent - true| / true"]
    if gt_depth is None:
        cols = cols[:1] + cols[2:4]
    fig = plt.figure(figsize=(2.3 * len(cols), 1.9 * len(frames) + 2.4))
    grid = fig.add_gridspec(len(frames) + 1, len(cols), height_ratios=[1] * len(frames) + [1.3])
    for r, t in enumerate(frames):
        panels = {"RGB": rgb[t], "raw depth": raw[t], "consistent depth": consistent[t]}
        if gt_depth is not None:
            panels["true depth"] = gt_depth[t]
            panels["|raw - true| / true"] = np.abs(raw[t] - gt_depth[t]) / gt_depth[t]
            panels["|consistent - true| / true"] = np.abs(consistent[t] - gt_depth[t]) / gt_depth[t]
        for c, name in enumerate(cols):
            ax = fig.add_subplot(grid[r, c])
            img = panels[name]
            if img.ndim == 3:
                ax.imshow(img)
            elif name.startswith("|"):
                ax.imshow(img, cmap="magma", vmin=0, vmax=0.3)
            else:
                ax.imshow(img, cmap="turbo", vmin=lo, vmax=hi)
            ax.set_xticks([]), ax.set_yticks([])
            if r == 0:
                ax.set_title(name, fontsize=8)
            if c == 0:
                ax.set_ylabel(f"frame {t}", fontsize=8)
    if gt_depth is not None:
        ax = fig.add_subplot(grid[-1, :])
        ax.plot(frame_log_scale(raw, gt_depth), "o-", label="raw (perceive)")
        ax.plot(frame_log_scale(consistent, gt_depth), "s-", label="consistent (depth stage)")
        ax.axhline(0, color="k", lw=0.5)
        ax.set_xlabel("frame"), ax.set_ylabel("log median(est / true)", fontsize=8)
        ax.legend(fontsize=7)
        ax.set_title("per-frame depth scale: drift (spread) and the video's scale bias (offset)", fontsize=8)
    fig.suptitle(f"depth {video_id}: depth colour range {lo:.2f}-{hi:.2f} m, relative error 0-0.3", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)
