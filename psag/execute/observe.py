"""What the MPM world records of itself at every exchange step (psag.robot.cosim's observer hook):
the material's force on each tool and on the supports, whether the tool touches the material, and
how near the tool comes to the obstacle (the avocado's pit)."""
from __future__ import annotations

import numpy as np

from psag.geometry import rotation


def inside_points(shapes, step: float) -> np.ndarray:
    """Points filling a collider's shapes (its frame) on a lattice of `step`; the surface's nearest
    lattice points at least, so a thin blade keeps a row of points."""
    pts = []
    for s in shapes:
        lo, hi = s.bounds()
        axes = [np.arange(lo[a], hi[a] + step / 2, step) for a in range(3)]
        g = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        d = s.sdf(g)
        keep = d <= max(0.0, float(d.min())) + 1e-9
        pts.append(g[keep])
    return np.concatenate(pts)


def min_sdf(shapes, pos, quat_wxyz, points_world: np.ndarray) -> np.ndarray:
    """Signed distance of world points to a collider (its shapes' union) at pose (pos, quat)."""
    R = rotation(quat_wxyz)
    local = (np.asarray(points_world, float) - np.asarray(pos, float)) @ R
    return np.min([s.sdf(local) for s in shapes], axis=0)


class Observer:
    def __init__(self, tools: list[str], contact_distance: float, obstacle: str | None, supports: list[str],
                 step: float = 0.002):
        self.tools, self.contact_distance, self.obstacle = list(tools), contact_distance, obstacle
        self.supports, self.step = list(supports), step
        self.rows: list[dict] = []
        self._tool_points = None

    def __call__(self, t: float, simulator, result) -> None:
        names = simulator.collider_names
        cols = {c.name: c for c in simulator.colliders}
        x = simulator.state().x
        tool = self.tools[0]
        pos, q = simulator.tool_pose(tool)
        contact = bool(len(x)) and float(min_sdf(cols[tool].shapes, pos, q, x).min()) <= self.contact_distance
        obstacle_min = float("nan")
        if self.obstacle is not None:
            if self._tool_points is None:
                self._tool_points = inside_points(cols[tool].shapes, self.step)
            world = self._tool_points @ rotation(q).T + pos
            o = cols[self.obstacle]
            obstacle_min = float(min_sdf(o.shapes, o.pos, o.quat, world).min())
        support = sum(float(np.linalg.norm(result.wrench[names.index(s)][:3])) for s in self.supports if s in names)
        self.rows.append({"time": round(float(t), 9), "tool_force_N": float(np.linalg.norm(result.wrench[names.index(tool)][:3])),
                          "support_mpm_N": support, "tool_contact": contact, "obstacle_min_m": obstacle_min})
