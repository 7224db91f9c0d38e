"""Perception scored against the corpus ground truth (one video): the numbers of perceive.json."""
from __future__ import annotations

import numpy as np

from psag.perception import metrics
from psag.perception.groundtruth import GroundTruth
from psag.perception.gtflow import gt_flow


def gt_flows(gt: GroundTruth) -> np.ndarray:
    return np.stack([gt_flow(gt, t) for t in range(gt.frames - 1)])


def static_mask(gt: GroundTruth) -> np.ndarray:
    return np.isin(gt.instance, sorted(gt.static_ids()))


def evaluate(percept, gt: GroundTruth, flows_true: np.ndarray | None = None) -> dict:
    flows_true = gt_flows(gt) if flows_true is None else flows_true
    labels = set(percept.video.labels)
    objects = [k for k, c in gt.category.items() if c in labels and (gt.instance == k).any()]
    matches = metrics.match_instances(percept.tracks.instance, gt.instance, objects)
    per_object = {gt.names[k]: round(iou, 4) for k, (_, iou) in matches.items()}
    valid = percept.flow_valid
    return {
        "depth_abs_rel": metrics.abs_rel(percept.depth, gt.depth),
        "depth_delta1": metrics.delta1(percept.depth, gt.depth),
        "temporal_consistency": metrics.temporal_consistency(percept.depth, gt.depth, gt.world_from_camera,
                                                             flows_true, static_mask(gt), gt.K),
        "flow_epe_px": metrics.epe(percept.flow_fwd, flows_true),
        "flow_epe_consistent_px": metrics.epe(percept.flow_fwd, flows_true, valid) if valid.any() else float("nan"),
        "flow_consistent_fraction": float(valid.mean()),
        "mask_iou": float(np.mean(list(per_object.values()))) if per_object else float("nan"),
        "mask_iou_per_object": per_object,
        "tracks": len(percept.tracks.labels),
        "objects": len(objects),
        "detections": int(sum(len(d) for d in percept.detections)),
    }
