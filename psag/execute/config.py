"""ExecuteConfig: the `execute` section of params.yaml after the profile is applied.

Trials are `trials_per_scene` seeds of every scene in `scenes` (psag/corpus/scenes/test/); each seed
draws the trial's variation (placement, yaw, material factors, camera seed) within `variation`.
The transfer section supplies the cell, the robot and the tool mounts (the same cell the programs
are made for); `sim` sizes the MPM world of the trial (its own materials, not the twin's presets).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from psag.transfer.config import TEST_SCENES

METHOD_NAMES = ("psag", "psag_no_contact", "psag_no_ref", "psag_no_force", "yodo", "tf", "irl", "iw")


@dataclass(frozen=True)
class VariationRanges:
    shift_m: float = 0.02                          # |dx|, |dy| of the objects on the table [m]
    yaw_deg: float = 20.0                          # |yaw| about the object's vertical axis [deg]
    E: tuple[float, float] = (0.7, 1.4)            # factor on the material's Young's modulus (viscosity of a fluid)
    yield_stress: tuple[float, float] = (0.7, 1.4)  # factor on its yield stress (where it has one)

    def __post_init__(self) -> None:
        if self.shift_m < 0 or self.yaw_deg < 0:
            raise ValueError("variation.shift_m and variation.yaw_deg must be >= 0")
        for name in ("E", "yield_stress"):
            lo, hi = getattr(self, name)
            if not 0 < lo <= hi:
                raise ValueError(f"variation.{name}: need 0 < low <= high, got {(lo, hi)}")


@dataclass(frozen=True)
class WorldSim:
    res: int = 32                  # MPM grid cells along the world box's longest side
    # a task whose thin walls need a finer grid (the cup a liquid pours into: the corpus's builder
    # thickens walls to 1.6 cells, which at a coarse grid close the cup)
    res_by_task: dict[str, int] = field(default_factory=dict)
    particles: int = 6000          # particle budget of the trial's material bodies
    dt: float = 5e-4               # corpus builder's bound (the co-simulation's step follows robot.mpm_dt_max / CFL)
    margin_m: float = 0.03         # room added round the scene's box for the varied placement
    device: str = "cpu"


@dataclass(frozen=True)
class ExecuteConfig:
    scenes: tuple[str, ...] = TEST_SCENES
    trials_per_scene: int = 2
    seed: int = 0
    variation: VariationRanges = VariationRanges()
    methods: tuple[str, ...] = METHOD_NAMES
    # each method's own parameters (MethodContext.params): lambdas, k2, ... ; absent = {}
    methods_params: dict[str, dict[str, Any]] = field(default_factory=dict)
    psag_source: str = "ground"     # the demonstration's PSAG for PSAG's program: data/<psag_source>/<video>
    k2: float = 0.003               # Eq. 2 gain along the contact normal [m/N] where a method names none
    force_limit: float = 60.0       # |f| on the tool that stops the arm [N]
    settle_s: float = 0.3           # the rollout runs this long past the program's end
    contact_distance_m: float = 0.004   # observables: the tool is in contact within this of the material
    sim: WorldSim = WorldSim()
    meshcat: bool = True            # write meshcat.html per trial and method

    def __post_init__(self) -> None:
        unknown = sorted(set(self.scenes) - set(TEST_SCENES))
        if not self.scenes or unknown:
            raise ValueError(f"scenes: unknown test scene {unknown[0]!r} (known: {list(TEST_SCENES)})" if unknown
                             else "scenes: at least one test scene")
        bad = sorted(set(self.methods) - set(METHOD_NAMES))
        if not self.methods or bad:
            raise ValueError(f"methods: unknown method {bad[0]!r} (methods: {list(METHOD_NAMES)})" if bad
                             else "methods: at least one method")
        if self.trials_per_scene < 1:
            raise ValueError(f"trials_per_scene must be >= 1, got {self.trials_per_scene}")
        if self.psag_source not in ("graph", "graph_gt", "ground", "ground_gt"):
            raise ValueError(f"psag_source must be graph, graph_gt, ground or ground_gt, got {self.psag_source!r}")
        if not (self.k2 >= 0 and self.force_limit > 0 and self.settle_s >= 0 and self.contact_distance_m > 0):
            raise ValueError("k2, settle_s must be >= 0; force_limit, contact_distance_m > 0")
