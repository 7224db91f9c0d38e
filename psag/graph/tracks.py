"""Perceived tracks a tracker broke, joined again: one object's masks under two track ids.

A tracker that loses an object for a frame or two (an occluder, a missed detection) starts a new
track when it sees the object again, and at such a hand-over it may split one object's mask between
the old track and the new, or start the new track on a false detection a frame before the object
is found again. Two tracks of one label are taken for one object when they are seen together in
at most one frame (the hand-over); a label seen twice at once for longer is two objects (a cut's
pieces, two hands). A joined track keeps the earlier track's id.
"""
from __future__ import annotations

import numpy as np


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
