"""Associate per-frame detections (no identities) into instance tracks along the optical flow.

Each live track's mask is carried into the next frame with the backward flow; detections of the same
label are matched to the carried masks by IoU (Hungarian). A track without a match coasts on its
carried mask for up to `max_missed` frames; an unmatched detection scoring at least `min_score`
starts a track; tracks detected in fewer than `min_length` frames are dropped as spurious. A track is
carried back along the forward flow for up to `max_missed` frames before its first detection.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from psag.perception.backends.base import Detection
from psag.perception.flow import warp


@dataclass
class Track:
    id: int
    label: str
    mask: np.ndarray
    missed: int = 0
    detected: int = 0
    # per frame it appears in: (frame, score or None when carried, mask, index of the detection)
    history: list[tuple[int, float | None, np.ndarray, int | None]] = field(default_factory=list)


@dataclass
class TrackResult:
    instance: np.ndarray                          # (T, H, W) uint16, 0 = none, else track id (1..N)
    labels: dict[int, str]                        # track id -> label
    rows: list[dict]                              # one per (frame, track)
    assignment: list[list[int | None]]            # per frame, per detection: its final track id or None


def iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 0.0


def track(detections: list[list[Detection]], fwd_flow: np.ndarray, bwd_flow: np.ndarray, cfg,
          shape: tuple[int, int]) -> TrackResult:
    """Tracks of the detections of every frame; fwd_flow[t] maps frame t pixels to frame t+1,
    bwd_flow[t] frame t+1 pixels to frame t."""
    T = len(detections)
    live: list[Track] = []
    done: list[Track] = []
    next_id = 1
    for t in range(T):
        dets = detections[t]
        if t > 0:
            for tr in live:
                tr.mask = warp(tr.mask, bwd_flow[t - 1], nearest=True)
        cost = np.zeros((len(live), len(dets)))
        for i, tr in enumerate(live):
            for j, d in enumerate(dets):
                if d.label == tr.label:
                    cost[i, j] = iou(tr.mask, d.mask)
        matched_t, matched_d = set(), set()

        def accept(i, j):
            tr, d = live[i], dets[j]
            tr.mask, tr.missed, tr.detected = d.mask, 0, tr.detected + 1
            tr.history.append((t, d.score, d.mask, j))
            matched_t.add(i)
            matched_d.add(j)

        if cost.size:
            for i, j in zip(*linear_sum_assignment(-cost)):
                if cost[i, j] >= cfg.min_iou:
                    accept(i, j)
        # second pass: a fast object outruns its carried mask; same label and a near centroid still match
        gate = cfg.gate_fraction * float(np.hypot(*shape))
        pairs = sorted((_centroid_distance(live[i].mask, dets[j].mask), i, j)
                       for i in range(len(live)) for j in range(len(dets))
                       if i not in matched_t and j not in matched_d and live[i].label == dets[j].label)
        for dist, i, j in pairs:
            if dist < gate and i not in matched_t and j not in matched_d:
                accept(i, j)
        still = []
        for i, tr in enumerate(live):
            if i not in matched_t:
                tr.missed += 1
                if tr.missed > cfg.max_missed or not tr.mask.any():
                    done.append(tr)
                    continue
                tr.history.append((t, None, tr.mask, None))
            still.append(tr)
        live = still
        for j, d in enumerate(dets):
            if j not in matched_d and d.score >= cfg.min_score:
                tr = Track(next_id, d.label, d.mask, detected=1, history=[(t, d.score, d.mask, j)])
                next_id += 1
                live.append(tr)
    done += live
    kept = sorted((tr for tr in done if tr.detected >= cfg.min_length), key=lambda tr: tr.history[0][0])
    for tr in kept:
        _carry_back(tr, fwd_flow, cfg.max_missed)
    return _compose(kept, detections, T, shape)


def _centroid_distance(a: np.ndarray, b: np.ndarray) -> float:
    if not a.any() or not b.any():
        return float("inf")
    ya, xa = np.nonzero(a)
    yb, xb = np.nonzero(b)
    return float(np.hypot(xa.mean() - xb.mean(), ya.mean() - yb.mean()))


def _carry_back(tr: Track, fwd_flow: np.ndarray, max_missed: int) -> None:
    """Extend a track before its first detection along the forward flow (an early miss is filled)."""
    first, _, mask, _ = tr.history[0]
    for t in range(first - 1, max(-1, first - 1 - max_missed), -1):
        mask = warp(mask, fwd_flow[t], nearest=True)
        if not mask.any():
            break
        tr.history.insert(0, (t, None, mask, None))


def _compose(tracks: list[Track], detections, T: int, shape) -> TrackResult:
    H, W = shape
    instance = np.zeros((T, H, W), np.uint16)
    labels, rows = {}, []
    assignment: list[list[int | None]] = [[None] * len(d) for d in detections]
    for new_id, tr in enumerate(tracks, start=1):
        labels[new_id] = tr.label
        # a carried mask's tail after the last detection is dropped (the object may have left)
        last_detected = max(f for f, s, _, _ in tr.history if s is not None)
        for frame, score, mask, j in tr.history:
            if frame > last_detected:
                continue
            rows.append(dict(frame=frame, track=new_id, label=tr.label, score=score, mask=mask,
                             source="detected" if score is not None else "carried"))
            if j is not None:
                assignment[frame][j] = new_id
    # paint carried masks first, then detections by increasing score: the surest mask wins overlaps
    for r in sorted(rows, key=lambda r: (r["score"] is not None, r["score"] or 0.0)):
        instance[r["frame"]][r["mask"]] = r["track"]
    for r in rows:
        r["area_px"] = int((instance[r["frame"]] == r["track"]).sum())
    return TrackResult(instance, labels, rows, assignment)
