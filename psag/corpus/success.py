"""Task success from ground truth, on the final simulator state (and, for the avocado, every frame).

Checks (scene spec `success.check`):
- `pieces`: the body ends in exactly `pieces` pieces; with `avoid: {tool, obstacle}` the tool's
  surface never enters the obstacle and no particle lies inside it (the knife goes round the pit).
- `pour`: at least `min_in` of the liquid's mass inside the receptacle's cavity, at most
  `max_on_table` of it resting outside it within `rest_height` of a support's top face.
- `flatten`: the body's height (5th to 95th percentile of z) falls by at least `min_reduction`
  and it stays one piece.
"""
from __future__ import annotations

import numpy as np

import psag.sim as sim
from psag.corpus.errors import CorpusError

CHECKS = ("pieces", "pour", "flatten")


def evaluate(spec, s: sim.Simulator, first: sim.ParticleState, pieces_final: dict[str, int],
             avoid_min_distance: float | None, video: str) -> dict:
    c = dict(spec.success)
    check = c.get("check")
    if check not in CHECKS:
        raise CorpusError(f"video {video!r}: success.check {check!r} is not one of {CHECKS}")
    body = c.get("body")
    if body not in s.body_names:
        raise CorpusError(f"video {video!r}: success.body {body!r} is not a material body of the scene")
    last = s.state()
    out: dict = {"check": check, "body": body}
    if check == "pieces":
        out["pieces"] = pieces_final[body]
        out["pieces_expected"] = int(c.get("pieces", 2))
        ok = out["pieces"] == out["pieces_expected"]
        if "avoid" in c:
            obstacle = c["avoid"]["obstacle"]
            inside = sim.observables.signed_distance(s, obstacle, last.x[last.of(body)]) < 0
            out["tool_obstacle_min_distance_m"] = avoid_min_distance
            out["particles_inside_obstacle"] = int(inside.sum())
            ok = ok and avoid_min_distance is not None and avoid_min_distance >= 0 and not inside.any()
        out["success"] = bool(ok)
    elif check == "pour":
        cup = c["receptacle"]
        frac_in = sim.observables.fraction_inside(s, cup, body, last)
        sel = last.of(body)
        m = s.particle_mass[sel]
        x = last.x[sel]
        in_cup = _inside_cavity(s, cup, x)
        low = np.zeros(len(x), bool)
        for top in c["supports"].values():
            low |= x[:, 2] < float(top) + float(c.get("rest_height", 0.015))
        on_table = float(m[low & ~in_cup].sum() / m.sum())
        out.update(in_receptacle=frac_in, on_table=on_table, min_in=float(c.get("min_in", 0.95)),
                   max_on_table=float(c.get("max_on_table", 0.05)))
        out["success"] = bool(frac_in >= out["min_in"] and on_table <= out["max_on_table"])
    else:
        z0, z1 = first.x[first.of(body), 2], last.x[last.of(body), 2]
        h0, h1 = sim.observables.height_extent(z0), sim.observables.height_extent(z1)
        out.update(height_start_m=h0, height_end_m=h1, reduction=1 - h1 / h0, pieces=pieces_final[body],
                   min_reduction=float(c.get("min_reduction", 0.3)))
        out["success"] = bool(out["reduction"] >= out["min_reduction"] and out["pieces"] == 1)
    return out


def _inside_cavity(s: sim.Simulator, container: str, points: np.ndarray) -> np.ndarray:
    i = s.collider_names.index(container)
    col = s.colliders[i]
    pos, quat = s.tool_pose(container) if col.kinematic else (col.pos, col.quat)
    # the same quarter-cell margin as psag.sim.observables.fraction_inside: contact holds material
    # at the cavity's surface, not strictly inside it
    return sim.observables.inside_cavity(col.cavity, pos, quat, points, 0.25 * s.dx)
