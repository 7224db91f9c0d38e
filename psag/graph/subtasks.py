"""Subtasks: the video split where contacts are made or broken (or an object splits).

The per-frame set of touching pairs is debounced (a change must hold `min_frames` frames, so one
noisy frame does not split the video); every frame where the debounced set changes starts a new
subtask. Each subtask's goal is the set of relations the next subtask starts with (the last
subtask's goal is the final frame's relations), as the grounding stage optimizes towards.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Subtask:
    index: int
    start: int
    end: int                      # exclusive
    trigger: str                  # start | contact_made | contact_broken | split
    src: str | None
    dst: str | None
    label: str
    goal: list[tuple[str, str]]   # touching pairs at the start of the next subtask


def debounce(sets: list[frozenset], min_frames: int) -> list[frozenset]:
    """Each frame's set, where a change counts only once it holds `min_frames` consecutive frames."""
    out, cur = [], sets[0] if sets else frozenset()
    for t, s in enumerate(sets):
        if s != cur and all(sets[u] == s for u in range(t, min(t + min_frames, len(sets)))):
            cur = s
        out.append(cur)
    return out


def split_subtasks(contact_sets: list[frozenset], splits: dict[int, list[tuple[str, str]]],
                   min_frames: int) -> list[Subtask]:
    """Subtasks of a video from its per-frame touching pairs and its splits (frame -> [(parent, child)])."""
    n = len(contact_sets)
    if n == 0:
        return []
    sets = debounce(contact_sets, min_frames)
    cuts = [(0, "start", None, None)]
    for t in range(1, n):
        if t in splits:
            p, c = splits[t][0]
            cuts.append((t, "split", p, c))
        elif sets[t] != sets[t - 1]:
            # pairs as sorted tuples: frozensets only order by inclusion, which left the pick to hash order
            made = sorted(tuple(sorted(p)) for p in sets[t] - sets[t - 1])
            broken = sorted(tuple(sorted(p)) for p in sets[t - 1] - sets[t])
            if made:
                cuts.append((t, "contact_made", *made[0]))
            else:
                cuts.append((t, "contact_broken", *broken[0]))
    out = []
    for i, (start, trig, a, b) in enumerate(cuts):
        end = cuts[i + 1][0] if i + 1 < len(cuts) else n
        goal_frame = end if end < n else n - 1
        label = {"start": "initial", "contact_made": f"{a} touches {b}", "contact_broken": f"{a} leaves {b}",
                 "split": f"{a} splits off {b}"}[trig]
        goal = sorted(tuple(sorted(p)) for p in sets[goal_frame])
        out.append(Subtask(i, start, end, trig, a, b, label, goal))
    return out


def boundary_error(predicted: list[int], truth: list[int]) -> float | None:
    """Mean over true boundaries of the distance (frames) to the nearest predicted one (None: no true ones)."""
    if not truth:
        return None
    if not predicted:
        return float("inf")
    return sum(min(abs(p - t) for p in predicted) for t in truth) / len(truth)
