"""Objects of interest: interaction levels propagated from the hands, and roles inferred from contacts.

An interaction is a contact between two objects that is made or broken during the video, or that
lasts while one of the two is active (its points move or deform by more than the motion
threshold, see `motion`). A resting contact between two still objects (a mug on the table the whole video) is
not one, so the table does not pull every distractor standing on it into the graph.
Levels: the hands are 0 (the only given roots); an object interacting with a level-k object is
level k+1; objects beyond `levels` or never reached are distractors and are dropped.
Roles: the tool is the level-1 object the hands touch longest; the object is the one the tool
touches longest; the receptacle is the kept object the object touches longest besides the tool
(resting contacts included); a hand can
be the receptacle (holding the avocado). Objects kept without one of these roles are `other`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass
class Hierarchy:
    levels: dict[str, int]                # kept objects -> level (0 = hand)
    roles: dict[str, str]                 # kept objects -> hand | tool | object | receptacle | other
    dropped: list[str]                    # objects seen but never reached within the levels
    receptacle: str | None
    interactions: set[frozenset]          # pairs that count as interactions


def motion(clouds: list[dict[str, np.ndarray]], name: str, quantile: float = 0.75) -> float:
    """How far an object's points move: max over frames of a robust distance to its first seen points.

    Per frame, the `quantile` of nearest-neighbour distances from the frame's points to the first
    cloud and from the first cloud to the frame's, the smaller of the two: what occlusion hides
    leaves one direction at zero (a subset), what it reveals the other (a superset), while a moved
    or deformed object is far in both. Sliding along its own flat faces shows only at its edges,
    hence a high quantile rather than the median.
    """
    frames = [c[name] for c in clouds if name in c]
    if len(frames) < 2:
        return 0.0
    first = cKDTree(frames[0])
    out = 0.0
    for p in frames[1:]:
        fwd = np.quantile(first.query(p)[0], quantile)
        back = np.quantile(cKDTree(p).query(frames[0])[0], quantile)
        out = max(out, float(min(fwd, back)))
    return out


def interaction_pairs(contact_frames: dict[frozenset, set[int]], present: dict[frozenset, set[int]],
                      active: set[str]) -> set[frozenset]:
    """Pairs whose contact is made or broken while both are seen, or lasts with an active partner."""
    out = set()
    for pair, frames in contact_frames.items():
        seen = present.get(pair, frames)
        changes = bool(seen - frames)
        if changes or (pair & active):
            out.add(pair)
    return out


def propagate(roots: list[str], pairs: set[frozenset], max_level: int) -> dict[str, int]:
    level = {r: 0 for r in roots}
    frontier = list(roots)
    while frontier:
        nxt = []
        for n in frontier:
            if level[n] >= max_level:
                continue
            for p in pairs:
                if n in p:
                    (m,) = p - {n} if len(p) == 2 else (n,)
                    if m not in level:
                        level[m] = level[n] + 1
                        nxt.append(m)
        frontier = nxt
    return level


def _longest(candidates, partner: str, contact_frames, exclude=()) -> str | None:
    best, best_n = None, 0
    for c in sorted(candidates):
        if c in exclude or c == partner:
            continue
        n = len(contact_frames.get(frozenset((c, partner)), ()))
        if n > best_n:
            best, best_n = c, n
    return best


def build_hierarchy(objects: list[str], hands: list[str], contact_frames: dict[frozenset, set[int]],
                    present: dict[frozenset, set[int]], active: set[str], max_level: int) -> Hierarchy:
    """Levels and roles of `objects` (hands among them) from per-frame contacts."""
    pairs = interaction_pairs(contact_frames, present, active | set(hands))
    level = propagate([h for h in hands if h in objects], pairs, max_level)
    kept = set(level)
    roles = {n: "hand" for n in hands if n in kept}
    inter = {p: f for p, f in contact_frames.items() if p in pairs}
    among_kept = {p: f for p, f in contact_frames.items() if p <= kept}   # resting contacts count for roles
    tool = max(((sum(len(inter.get(frozenset((h, n)), ())) for h in hands), n)
                for n in sorted(kept - set(hands)) if level[n] == 1), default=(0, None))
    tool = tool[1] if tool[0] > 0 else None
    obj = _longest(kept - set(hands), tool, inter) if tool else None
    receptacle = _longest(kept, obj, among_kept, exclude={tool}) if obj else None
    for name, role in ((tool, "tool"), (obj, "object"), (receptacle, "receptacle")):
        if name is not None:
            roles[name] = role
    for n in kept:
        roles.setdefault(n, "other")
    dropped = sorted(set(objects) - kept)
    return Hierarchy(level, roles, dropped, receptacle, pairs)
