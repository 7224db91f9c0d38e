"""CorpusConfig: the `corpus` section of params.yaml after the profile is applied.

Loaded by psag.config.load_config("corpus", CorpusConfig); every size that a profile fixes (image
size, clip length, grid, particle count, dt) lives here, so `ci` and `default` differ only in data.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from psag.stage import check_id


@dataclass(frozen=True)
class RenderConfig:
    width: int = 320
    height: int = 240
    fps: float = 20.0
    hfov_deg: float = 58.0
    # hand-held camera: amplitude of the smooth wobble of the eye (m) and of the view direction (deg)
    shake_m: float = 0.004
    shake_deg: float = 0.6
    contact_sheet_frames: int = 4

    def __post_init__(self) -> None:
        if self.width < 16 or self.height < 16:
            raise ValueError(f"render.width/height must be >= 16, got {self.width}x{self.height}")
        if not (1.0 <= self.fps <= 120.0):
            raise ValueError(f"render.fps must lie in [1, 120], got {self.fps}")
        if not (10.0 <= self.hfov_deg <= 120.0):
            raise ValueError(f"render.hfov_deg must lie in [10, 120], got {self.hfov_deg}")
        if self.contact_sheet_frames < 1:
            raise ValueError("render.contact_sheet_frames must be >= 1")
        # a hand-held wobble of inf or NaN renders NaN camera poses and zero depth (seen with .inf)
        if not (math.isfinite(self.shake_m) and 0.0 <= self.shake_m <= 0.05):
            raise ValueError(f"render.shake_m must be a finite amplitude in [0, 0.05] m, got {self.shake_m}")
        if not (math.isfinite(self.shake_deg) and 0.0 <= self.shake_deg <= 10.0):
            raise ValueError(f"render.shake_deg must be a finite angle in [0, 10] deg, got {self.shake_deg}")


@dataclass(frozen=True)
class SimulationConfig:
    res: int = 48                 # grid cells along the longest side of the scene's simulation box
    particles: int = 20000        # particle budget of the scene (all bodies), sets the lattice spacing
    dt: float = 1.0e-4            # engine substep [s]
    steps_per_frame: int = 1      # action steps (one twist each) per rendered frame
    device: str = "cpu"

    def __post_init__(self) -> None:
        if self.res < 8:
            raise ValueError(f"sim.res must be >= 8, got {self.res}")
        if self.particles < 100:
            raise ValueError(f"sim.particles must be >= 100, got {self.particles}")
        if not (0.0 < self.dt < 0.01):
            raise ValueError(f"sim.dt must lie in (0, 0.01) s, got {self.dt}")
        if self.steps_per_frame < 1:
            raise ValueError("sim.steps_per_frame must be >= 1")


@dataclass(frozen=True)
class GroundTruthConfig:
    # two objects are in contact when their surfaces (particle centres for material) come closer
    # than this; particles are points, so material contacts use threshold + half the lattice spacing
    contact_threshold_m: float = 0.004
    # particles closer than link_cells lattice spacings belong to one piece
    link_cells: float = 1.8
    # a connected component with fewer than this fraction of its body's particles is debris
    piece_min_fraction: float = 0.04
    surface_samples: int = 2000   # points sampled on each rigid mesh for distance queries

    def __post_init__(self) -> None:
        if not (self.contact_threshold_m > 0 and math.isfinite(self.contact_threshold_m)):
            raise ValueError("gt.contact_threshold_m must be positive")
        if not (1.0 <= self.link_cells <= 4.0):
            raise ValueError(f"gt.link_cells must lie in [1, 4], got {self.link_cells}")
        if not (0.0 < self.piece_min_fraction < 0.5):
            raise ValueError("gt.piece_min_fraction must lie in (0, 0.5)")


@dataclass(frozen=True)
class VideoConfig:
    scene: str                    # scene spec: a name under psag/corpus/scenes/ or a path to a YAML file
    seconds: float = 3.0          # clip length; the scripted demonstration is stretched to it
    seed: int = 0                 # procedural geometry, appearance and camera wobble

    def __post_init__(self) -> None:
        if not (0.2 <= self.seconds <= 60.0):
            raise ValueError(f"seconds must lie in [0.2, 60], got {self.seconds}")


@dataclass(frozen=True)
class CorpusConfig:
    videos: dict[str, VideoConfig] = field(default_factory=dict)
    render: RenderConfig = RenderConfig()
    sim: SimulationConfig = SimulationConfig()
    gt: GroundTruthConfig = GroundTruthConfig()

    def __post_init__(self) -> None:
        for vid in self.videos:
            check_id(vid, f"videos.{vid}: video id")
