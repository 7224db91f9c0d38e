"""GroundConfig: the `ground` section of params.yaml (learning to simulate, Eq. 1).

The twin is coarse by default: `res` grid cells along the longest side of the box that holds the
material over the video, about `particles` material points, a time step from the CFL limit of the
category presets, and one twist per actuated node every `action_dt` seconds. Solids are stepped
with mass scaling (density x `mass_scale`, gravity / `mass_scale`, so weights and stresses are those
of the presets while the stable time step grows by its square root); a weakly compressible fluid's
bulk modulus is lowered until its sound speed is `fluid_sound_speed` (a numerical stiffness, kept
several times above any flow speed of the tasks).
"""
from __future__ import annotations

import math
from dataclasses import dataclass


SOURCES = {"graph": "ground", "graph_gt": "ground_gt"}   # PSAG source -> output folder under data/


@dataclass(frozen=True)
class GroundConfig:
    # the PSAGs grounded: data/<source>/<video>/ for each source (graph_gt: the upper bound from
    # ground-truth perception), written to data/ground/<video>/ and data/ground_gt/<video>/
    sources: tuple[str, ...] = ("graph",)
    # --- the digital twin
    res: int = 24                   # grid cells along the longest side of the material's box
    particles: int = 2000           # material points over all deformable nodes (lattice spacing <= dx / 2)
    margin_m: float = 0.02          # room around the material's extent over the video
    cfl: float = 0.45               # dt = cfl * dx / fastest wave speed ...
    dt_max: float = 4.0e-3          # ... at most this
    mass_scale: float = 16.0        # solids only, and only in a twin without fluid (1 = off)
    fluid_sound_speed: float = 5.0  # m/s, bulk modulus of fluids lowered to reach it (0 = preset)
    damping: float = 0.0            # grid damping (1/s)
    min_tool_cells: float = 2.0     # rigid colliders are dilated to at least this many cells thick
    # --- actions
    action_dt: float = 0.2          # s, one twist per actuated node per action step
    smooth_frames: float = 2.0      # sigma (frames) on the reference poses (positions: local quadratic, rotations: Gaussian)
    moving_m: float = 0.01          # a node whose reference moves this far (or turns 10 degrees) is actuated
    # --- Eq. 1
    lambda1: float = 1.0            # contact KL (+ separation cost of a cut)
    lambda2: float = 1.0            # pose distance to the reference, receptacle frame
    lambda3: float = 0.05           # work of the actions, J
    contact_tau_cells: float = 0.5  # soft contact weight exp(-max(sdf, 0) / (tau dx)) of a particle
    contact_sigma_m: float = 0.008  # Gaussian smoothing of the PSAG's contact points into a distribution
    separation_gap_cells: float = 1.0   # a cut's parts must end this far apart
    rotation_length_m: float = 0.05     # D: a rotation of 1 rad counts as this displacement
    physical_forces: bool = True    # the wrench from one more rollout without mass scaling (twin.force_scene)
    iterations: int = 4             # Adam iterations per subtask with contact ...
    plateau: float = 0.01           # ... ended at an iterate lowering the best loss by less than this fraction (0: never)
    lr: float = 0.01                # Adam step on twist components (m/s, rad/s)
    segment: int = 64               # substeps between the backward's checkpoints
    seed: int = 0
    device: str = "cpu"
    # --- evaluation (the corpus's own scene replays the twists)
    evaluate: bool = True

    def __post_init__(self) -> None:
        if self.res < 12 or self.particles < 100:
            raise ValueError(f"ground: res must be >= 12 and particles >= 100, got {self.res}, {self.particles}")
        for name in ("margin_m", "cfl", "dt_max", "action_dt", "contact_tau_cells", "contact_sigma_m",
                     "rotation_length_m", "lr", "min_tool_cells"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"ground: {name} must be positive and finite, got {v}")
        if not self.cfl < 1:
            raise ValueError(f"ground: cfl must be below 1, got {self.cfl}")
        if self.mass_scale < 1 or self.fluid_sound_speed < 0 or self.damping < 0 or self.smooth_frames < 0:
            raise ValueError("ground: mass_scale >= 1, fluid_sound_speed >= 0, damping >= 0, smooth_frames >= 0")
        for name in ("lambda1", "lambda2", "lambda3", "separation_gap_cells", "moving_m"):
            if getattr(self, name) < 0:
                raise ValueError(f"ground: {name} must be >= 0, got {getattr(self, name)}")
        bad = [x for x in self.sources if x not in SOURCES]
        if bad or not self.sources:
            raise ValueError(f"ground: sources must be some of {sorted(SOURCES)}, got {list(self.sources)}")
        if not 0 <= self.plateau < 1:
            raise ValueError(f"ground: plateau must lie in [0, 1), got {self.plateau}")
        if self.iterations < 0 or self.segment < 1:
            raise ValueError(f"ground: iterations must be >= 0 and segment >= 1")
