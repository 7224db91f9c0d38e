"""Perceived tracks a tracker broke, joined again: one object's masks under two track ids.

A tracker that loses an object for a frame or two (an occluder, a missed detection) starts a new
track when it sees the object again, and at such a hand-over it may split one object's mask between
the old track and the new, or start the new track on a false detection a frame before the object
is found again. Two tracks of one label are taken for one object when they are seen together in
at most one frame (the hand-over); a label seen twice at once for longer is two objects (a cut's
pieces, two hands). A joined track keeps the earlier track's id.
Before they are joined, detections on the background are taken out (`drop_below_support`): where the
world is anchored on the support (the table top at z = 0, psag.graph.anchor), a detection whose
points lie mostly under that plane is the floor or the room seen past the table's edge, not an
object the hand can handle; such a false detection starting a track a few frames before the object
is found would otherwise keep its track from being joined to the object's earlier one.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

BELOW_SUPPORT_M = 0.03    # a detection whose median point lies this far under the support plane is background


def drop_below_support(instance: np.ndarray, tracks: dict[int, str], heights: Callable[[int], np.ndarray],
                       support: set[int], margin: float = BELOW_SUPPORT_M) -> tuple[np.ndarray, dict[int, str], list]:
    """The instance masks (T,H,W) without the detections under the support plane (module docstring), the
    tracks still seen, and the (track, frame) detections taken out. `heights(t)`: frame t's (H,W) height of
    every pixel above the support plane (NaN where there is no depth); `support`: the support's track ids."""
    out, removed = instance, []
    for t in range(len(instance)):
        z = None
        for k in sorted(tracks):
            if k in support:
                continue
            sel = instance[t] == k
            if not sel.any():
                continue
            z = heights(t) if z is None else z
            zk = z[sel]
            zk = zk[np.isfinite(zk)]
            if len(zk) and float(np.median(zk)) < -margin:
                if out is instance:
                    out = instance.copy()
                out[t][sel] = 0
                removed.append((k, t))
    still = {k: v for k, v in tracks.items() if k in support or (out == k).any()}
    return out, still, removed


def join_broken_tracks(instance: np.ndarray, tracks: dict[int, str]) -> tuple[np.ndarray, dict[int, str]]:
    """The instance masks (T,H,W) and track labels with broken tracks joined (module docstring)."""
    seen = {k: set(np.flatnonzero((instance == k).any(axis=(1, 2))).tolist()) for k in tracks}
    groups: dict[int, list[int]] = {}         # kept id -> the ids joined into it (itself first)
    frames: dict[int, set[int]] = {}
    for k in sorted((k for k in tracks if seen[k]), key=lambda k: (min(seen[k]), k)):
        fits = []
        for g in groups:
            both = frames[g] & seen[k]
            if tracks[g] == tracks[k] and len(both) <= 1:
                fits.append((max(frames[g] - seen[k], default=-1), g))
        if fits:
            g = max(fits)[1]                  # the one last seen most recently before it
            groups[g].append(k)
            frames[g] |= seen[k]
        else:
            groups[k], frames[k] = [k], set(seen[k])
    joined = {k: g for g, members in groups.items() for k in members[1:]}
    if not joined:
        return instance, tracks
    out = instance.copy()
    for k, g in joined.items():
        out[instance == k] = g
    return out, {k: v for k, v in tracks.items() if k not in joined}
