"""Detecting a diverged state and naming its likely cause."""
from __future__ import annotations

import numpy as np

from .sizing import stable_dt


class SimulationDiverged(RuntimeError):
    """The particle state became non-finite or moved more than a cell in one substep."""

    def __init__(self, step: int, time: float, cause: str):
        self.step, self.time, self.cause = step, time, cause
        super().__init__(f"simulation diverged at action step {step} (t = {time:.4f} s): {cause}")


def stability_limits(sim) -> dict[str, float]:
    """Largest stable dt per material (sizing.stable_dt: CFL on the dilatational wave speed)."""
    return {m.name: stable_dt(sim.dx, [m]) for m in sim.scene.materials}


def diagnose(sim, twist_table: np.ndarray, vmax: float, n_bad: int) -> str:
    cfg = sim.cfg
    what = f"{n_bad} particles became NaN/inf" if n_bad else f"a particle moved {vmax * cfg.dt / sim.dx:.1f} cells in one substep"
    limits = stability_limits(sim)
    stiff = min(limits, key=limits.get)
    if cfg.dt > limits[stiff]:
        return (f"{what}; likely cause: time step too large for the stiffness of {stiff!r} "
                f"(dt = {cfg.dt:.2e} s, stable below about {limits[stiff]:.2e} s at dx = {sim.dx:.4f} m); "
                f"lower dt or the material's E")
    cell_speed = sim.dx / cfg.dt
    for i, name in enumerate(sim.collider_names):
        lo, hi = np.min([s.bounds()[0] for s in sim.colliders[i].shapes], 0), np.max([s.bounds()[1] for s in sim.colliders[i].shapes], 0)
        radius = 0.5 * float(np.linalg.norm(hi - lo))
        speed = float(np.linalg.norm(twist_table[i, :3]) + np.linalg.norm(twist_table[i, 3:]) * radius)
        if speed > 0.3 * cell_speed:
            return (f"{what}; likely cause: tool speed too high: {name!r} moves at up to {speed:.2f} m/s, "
                    f"{speed / cell_speed:.2f} cells per substep (keep it under 0.3, i.e. {0.3 * cell_speed:.2f} m/s)")
    return (f"{what}; no time-step or tool-speed limit is exceeded: check material parameters "
            f"(yield stress, viscosity) and colliders overlapping the material at the start")
