"""Eq. 1 on one loaded PSAG, as the ground stage and the transfer's re-optimisation both run it:
rigid fits made continuous over their box's half turns, the actuated nodes and the action schedule,
the twin, then Adam per subtask (psag.ground.optimize.ground)."""
from __future__ import annotations

import dataclasses
import time

from psag.ground.actions import actuated_nodes, schedule
from psag.ground.optimize import ground
from psag.ground.reference import without_flips
from psag.ground.twin import build_twin


@dataclasses.dataclass
class Grounded:
    twin: object            # psag.ground.twin.Twin
    schedule: object        # psag.ground.actions.Schedule
    result: object          # what psag.ground.optimize.ground returns
    twin_seconds: float


def ground_psag(psag, lib, cfg) -> Grounded:
    t0 = time.perf_counter()
    for n, t in psag.tracks.items():        # rigid fits are up to their box's half turns: keep them continuous
        if t.rigid and t.shape_index is not None:
            psag.tracks[n] = without_flips(t, lib.box_centre(int(t.shape_index), t.scale[0]))
    sigma = cfg.smooth_frames
    actuated = actuated_nodes(psag, cfg.moving_m, sigma)
    sched = schedule(psag, cfg.action_dt)
    twin = build_twin(psag, cfg, lib, actuated, sched.t0, sigma)
    t_twin = time.perf_counter() - t0
    return Grounded(twin, sched, ground(psag, twin, sched, cfg, sigma), t_twin)
