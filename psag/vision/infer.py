"""The trained networks applied to an image: metric depth, class probabilities, centre offsets, and
the grouping of a category's pixels into instances by their votes for an instance centre.

Used by the stage's validation and by the `learned` perceive backend. An image of any size is
resized to the working width (its aspect kept); the focal length is scaled with it, so depth is
metric for the camera's intrinsics; the outputs are resized back to the image.
"""
from __future__ import annotations

import pathlib
from dataclasses import dataclass

import cv2
import numpy as np
import torch
from scipy import ndimage

from psag.vision.config import GroupConfig
from psag.vision.nets import CATEGORIES, OFFSET_SCALE, DepthNet, SegNet, normalise

MODEL_FILES = ("depth.pt", "seg.pt")


@dataclass
class Models:
    depth: DepthNet
    seg: SegNet
    width: int                   # working width (px)
    group: GroupConfig


@dataclass
class Prediction:
    depth: np.ndarray            # (H, W) float32 m
    prob: np.ndarray             # (C, H, W) float32 class probabilities
    offset: np.ndarray           # (2, H, W) float32 offset to the instance centre, image px (x, y)


def load(models_dir: str | pathlib.Path) -> Models:
    d = pathlib.Path(models_dir)
    missing = [str(d / f) for f in MODEL_FILES if not (d / f).is_file()]
    if missing:
        raise FileNotFoundError(f"vision models not trained ({', '.join(missing)} missing); run `psag run vision`")
    dk, sk = (torch.load(d / f, weights_only=True) for f in MODEL_FILES)
    if tuple(sk["categories"]) != CATEGORIES:
        raise ValueError(f"{d / 'seg.pt'}: trained on categories {sk['categories']}, this code has {list(CATEGORIES)}")
    depth, seg = DepthNet(tuple(dk["channels"]), dk["width"]), SegNet(tuple(sk["channels"]))
    depth.load_state_dict(dk["state"])
    seg.load_state_dict(sk["state"])
    return Models(depth.eval(), seg.eval(), int(dk["width"]), GroupConfig(**sk["group"]))


def working_size(h: int, w: int, width: int) -> tuple[int, int]:
    return max(8, int(round(h * width / w))), width


def predict(models: Models, frames: list[np.ndarray], K: np.ndarray) -> list[Prediction]:
    """Depth, class probabilities and offsets of RGB frames (all of one size) taken with intrinsics K."""
    H, W = frames[0].shape[:2]
    h, w = working_size(H, W, models.width)
    small = np.stack([cv2.resize(f, (w, h), interpolation=cv2.INTER_AREA) if (h, w) != (H, W) else f for f in frames])
    f_work = float(K[0, 0]) * w / W
    with torch.no_grad():
        x = normalise(torch.from_numpy(small))
        depth = models.depth.metric(models.depth(x), f_work).numpy()
        logits, offset = models.seg(x)
        prob = torch.softmax(logits, 1).numpy()
        offset = offset.numpy() * OFFSET_SCALE * (W / w)
    out = []
    for i in range(len(frames)):
        def up(a):
            return cv2.resize(a, (W, H), interpolation=cv2.INTER_LINEAR) if (h, w) != (H, W) else a
        p = np.stack([up(c) for c in prob[i]])
        out.append(Prediction(up(depth[i]).astype(np.float32), (p / p.sum(0, keepdims=True)).astype(np.float32),
                              np.stack([up(c) for c in offset[i]]).astype(np.float32)))
    return out


def merge_overlapping(vx: np.ndarray, vy: np.ndarray, owner: np.ndarray, spread: float) -> np.ndarray:
    """Groups of votes merged while two groups' mean votes lie closer than `spread` times the sum of
    their vote clouds' RMS radii: a large object whose offsets scatter gives one broad cloud with
    several histogram peaks, while the pieces of a cut object give tight clouds apart (0: no merging)."""
    owner = owner.copy()
    while spread > 0:
        ids = np.unique(owner)
        if len(ids) < 2:
            break
        m = np.array([(vx[owner == k].mean(), vy[owner == k].mean()) for k in ids])
        rms = np.array([np.sqrt(((vx[owner == k] - mx) ** 2 + (vy[owner == k] - my) ** 2).mean())
                        for k, (mx, my) in zip(ids, m)])
        ratio = np.hypot(*(m[:, None] - m[None]).transpose(2, 0, 1)) / np.maximum(rms[:, None] + rms[None], 1e-6)
        np.fill_diagonal(ratio, np.inf)
        a, b = np.unravel_index(ratio.argmin(), ratio.shape)
        if ratio[a, b] >= spread:
            break
        owner[owner == ids[b]] = ids[a]
    return owner


def instances(pred: Prediction, categories, cfg: GroupConfig, scale: float = 1.0) -> list[tuple[int, float, np.ndarray]]:
    """(category index, score, mask) of every instance of the given categories: the pixels whose most
    probable class is the category (and probable enough), split by where their offsets point.
    `scale`: image px per working px (the peak radius is in working px)."""
    C, H, W = pred.prob.shape
    best = pred.prob.argmax(0)
    top = pred.prob.max(0)
    min_area = max(4, int(cfg.min_area_frac * H * W))
    r = cfg.peak_radius_px * scale
    ys, xs = np.mgrid[0:H, 0:W]
    out = []
    for c in categories:
        sel = (best == c) & (top >= cfg.min_prob)
        if sel.sum() < min_area:
            continue
        vx = np.clip(xs[sel] + pred.offset[0][sel], 0, W - 1)
        vy = np.clip(ys[sel] + pred.offset[1][sel], 0, H - 1)
        b = max(1.0, r / 2)      # vote histogram in bins of half the peak radius, smoothed, its local maxima
        hist, ex, ey = np.histogram2d(vx, vy, bins=(int(np.ceil(W / b)), int(np.ceil(H / b))), range=((0, W), (0, H)))
        hist = ndimage.gaussian_filter(hist, 1.0)
        peaks = np.argwhere((hist == ndimage.maximum_filter(hist, size=5)) & (hist > 0))
        centres = np.array([(ex[i] + b / 2, ey[j] + b / 2) for i, j in peaks])
        if len(centres) == 0:
            continue
        d = np.hypot(vx[:, None] - centres[None, :, 0], vy[:, None] - centres[None, :, 1])
        owner = d.argmin(1)
        counts = np.bincount(owner, minlength=len(centres))
        keep = counts >= min_area
        if not keep.any():
            keep = counts == counts.max()
        owner = np.where(keep[owner], owner, -1)
        if (owner < 0).any():    # votes of dropped peaks go to the nearest kept one
            d[:, ~keep] = np.inf
            owner = d.argmin(1)
        owner = merge_overlapping(vx, vy, owner, cfg.merge_spread)
        for k in np.unique(owner):
            mask = np.zeros((H, W), bool)
            mask[ys[sel][owner == k], xs[sel][owner == k]] = True
            if mask.sum() >= min_area:
                out.append((int(c), float(pred.prob[c][mask].mean()), mask))
    return out
