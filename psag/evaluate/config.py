"""EvaluateConfig: the `evaluate` section of params.yaml (success bounds per task, piece geometry).

The bounds are the paper's success criteria (Sec. IV-A) made numbers; the report states them.
Pieces are connected components of a body's final particles linked within `link_factor` lattice
spacings (the corpus links its ground-truth pieces the same way, `corpus.gt.link_cells`); a part
with less than `crumb_fraction` of the body's particles is a crumb, not a piece.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

TASKS = ("cutting_avocado", "cutting_vegetable", "pouring_liquid", "rolling_dough", "slicing_pizza")


def _check(obj, positive=(), fractions=()) -> None:
    for f in fields(obj):
        v = getattr(obj, f.name)
        if f.name in positive and not (v > 0 and math.isfinite(v)):
            raise ValueError(f"{type(obj).__name__}.{f.name} must be positive and finite, got {v}")
        if f.name in fractions and not (0.0 <= v <= 1.0):
            raise ValueError(f"{type(obj).__name__}.{f.name} must lie in [0, 1], got {v}")


@dataclass(frozen=True)
class AvocadoBounds:
    pieces: int = 2                     # cut cleanly in two around the pit
    min_obstacle_distance_m: float = 0.0  # the knife's closest approach to the pit over the rollout

    def __post_init__(self) -> None:
        if self.pieces < 1 or not math.isfinite(self.min_obstacle_distance_m):
            raise ValueError("avocado bounds: pieces >= 1 and a finite min_obstacle_distance_m")


@dataclass(frozen=True)
class VegetableBounds:
    pieces: int = 2
    # the cut surface's RMS distance from its best-fit plane, in particle lattice spacings (the lattice
    # alone leaves about a third of one; a sawn, jagged cut several)
    max_cut_rms_spacings: float = 1.0
    max_board_force_N: float = 20.0     # peak force between the tool and the board (demos peak at ~3 N)

    def __post_init__(self) -> None:
        if self.pieces < 1:
            raise ValueError("vegetable bounds: pieces >= 1")
        _check(self, positive=("max_cut_rms_spacings", "max_board_force_N"))


@dataclass(frozen=True)
class PourBounds:
    min_in: float = 0.95                # mass fraction inside the receptacle's cavity
    max_outside: float = 0.05           # mass fraction outside every container (spilled)

    def __post_init__(self) -> None:
        _check(self, fractions=("min_in", "max_outside"))


@dataclass(frozen=True)
class DoughBounds:
    min_contact: float = 0.9            # share of the plan's contact steps with the tool on the dough
    min_reduction: float = 0.3          # height (5th-95th percentile of z) reduced by at least this
    pieces: int = 1                     # not separated

    def __post_init__(self) -> None:
        if self.pieces < 1:
            raise ValueError("dough bounds: pieces >= 1")
        _check(self, fractions=("min_contact", "min_reduction"))


@dataclass(frozen=True)
class PizzaBounds:
    pieces: int = 2                     # two main parts
    max_crumbs: float = 0.04            # mass fraction in crumbs (torn off)
    max_tool_force_N: float = 20.0      # peak force of the material on the slicer (demos peak at ~1 N)

    def __post_init__(self) -> None:
        if self.pieces < 1:
            raise ValueError("pizza bounds: pieces >= 1")
        _check(self, positive=("max_tool_force_N",), fractions=("max_crumbs",))


@dataclass(frozen=True)
class SuccessBounds:
    link_factor: float = 1.8            # particles closer than this many lattice spacings touch
    crumb_fraction: float = 0.04        # parts with less of the body are crumbs
    cavity_margin: float = 0.5          # lattice spacings outside a cavity's surface that still count as in
    cutting_avocado: AvocadoBounds = AvocadoBounds()
    cutting_vegetable: VegetableBounds = VegetableBounds()
    pouring_liquid: PourBounds = PourBounds()
    rolling_dough: DoughBounds = DoughBounds()
    slicing_pizza: PizzaBounds = PizzaBounds()

    def __post_init__(self) -> None:
        if not (1.0 <= self.link_factor <= 4.0):
            raise ValueError(f"link_factor must lie in [1, 4], got {self.link_factor}")
        _check(self, fractions=("crumb_fraction",))
        if not (0.0 <= self.cavity_margin <= 2.0):
            raise ValueError(f"cavity_margin must lie in [0, 2] spacings, got {self.cavity_margin}")

    def of(self, task: str):
        if task not in TASKS:
            raise ValueError(f"unknown task {task!r} (tasks: {list(TASKS)})")
        return getattr(self, task)


@dataclass(frozen=True)
class EvaluateConfig:
    bounds: SuccessBounds = SuccessBounds()
    z: float = 1.959964                 # normal quantile of the Wilson intervals (95 %)

    def __post_init__(self) -> None:
        if not (0 < self.z < 10):
            raise ValueError(f"z must lie in (0, 10), got {self.z}")
