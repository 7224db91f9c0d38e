"""Validation figures of the trained networks on held-out scenes of the training distribution:
depth AbsRel and delta<1.25 of the metric output, semantic pixel accuracy, and the mask IoU of
instances matched one to one (Hungarian on IoU) with the rendered instances, missed and spurious.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

MATCH_IOU = 0.5     # a ground-truth instance matched below this counts as missed; a prediction as spurious


def depth_errors(pred: np.ndarray, gt: np.ndarray) -> tuple[float, float]:
    v = gt > 0
    rel = np.abs(pred[v] - gt[v]) / gt[v]
    ratio = np.maximum(pred[v] / gt[v], gt[v] / np.maximum(pred[v], 1e-9))
    return float(rel.mean()), float((ratio < 1.25).mean())


def match(pred_masks: list[np.ndarray], gt_masks: list[np.ndarray]) -> list[float]:
    """IoU of each ground-truth mask with the prediction matched to it (0 if none)."""
    if not gt_masks:
        return []
    iou = np.zeros((len(gt_masks), len(pred_masks)))
    for i, g in enumerate(gt_masks):
        for j, p in enumerate(pred_masks):
            inter = np.logical_and(g, p).sum()
            iou[i, j] = inter / max(1, np.logical_or(g, p).sum())
    out = [0.0] * len(gt_masks)
    if iou.size:
        for i, j in zip(*linear_sum_assignment(-iou)):
            out[i] = float(iou[i, j])
    return out


def instance_scores(pred: list[tuple[int, float, np.ndarray]], instance: np.ndarray, category: np.ndarray,
                    min_area: int) -> dict:
    """Matched IoUs, missed and spurious counts of one image (room and instances below min_area left out)."""
    gt = [(instance == k) for k in np.unique(instance) if k != 0 and (instance == k).sum() >= min_area]
    ious = match([m for _, _, m in pred], gt)
    matched = sum(i >= MATCH_IOU for i in ious)
    same_class = 0
    for g, iou in zip(gt, ious):
        if iou >= MATCH_IOU:
            cats = [c for c, _, m in pred if np.logical_and(m, g).sum() / max(1, np.logical_or(m, g).sum()) == iou]
            same_class += int(bool(cats) and cats[0] == int(np.bincount(category[g]).argmax()))
    return {"ious": ious, "missed": len(gt) - matched, "spurious": len(pred) - matched, "gt": len(gt),
            "class_agree": same_class, "matched": matched}
