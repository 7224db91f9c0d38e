"""Sizing a simulation: the wall layer around the box, and the stable time step."""
from __future__ import annotations

import numpy as np

WALL_CELLS = 3  # cells of the wall layer at each side of the grid (SimConfig.bound)
CFL = 0.45  # fraction of a cell the fastest (dilatational) wave may cross in one time step


def padded_box(lo, hi, res: int, bound: int = WALL_CELLS) -> tuple[np.ndarray, np.ndarray, float]:
    """The grid box around the box ``[lo, hi]`` where material may go: ``bound`` wall cells added
    at each side, so that ``res`` cells span the padded box's longest side. Returns (lo, hi, dx)."""
    if res <= 2 * bound:
        raise ValueError(f"padded_box: res {res} leaves no cell inside the {bound}-cell walls")
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    dx = float(np.max(hi - lo)) / (res - 2 * bound)
    return lo - bound * dx, hi + bound * dx, dx


def stable_dt(dx: float, materials) -> float:
    """Largest stable explicit time step for these materials at grid spacing dx (CFL on the
    dilatational wave speed)."""
    return min(CFL * dx / m.wave_speed for m in materials)
