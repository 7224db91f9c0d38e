"""GraphConfig: the `graph` section of params.yaml after the profile is applied.

Loaded by psag.config.load_config("graph", GraphConfig). `source` picks the perception behind the
point clouds: `gt` (the corpus's gt.zarr depth and instance masks) or `depth` (the depth stage's
consistent depth with the perceive stage's masks). The shape library and its encoder are the
helper stage `shapes` (psag.shapes, its own section `shapes`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal



@dataclass(frozen=True)
class GraphConfig:
    source: Literal["gt", "depth"] = "depth"
    # also built, into data/graph_<source>/, to measure what perception costs ("" = nothing more)
    compare_source: Literal["", "gt", "depth"] = "gt"
    levels: int = 3               # interaction levels kept below the hand (hand -> tool -> object -> receptacle)
    contact_threshold_m: float = 0.006    # min point-cloud distance under which two objects touch ...
    contact_threshold_px: float = 0.0     # ... or under this many pixel footprints at their range (0 = off)
    motion_threshold_m: float = 0.005     # an object whose points move more than this is dynamic ...
    motion_noise_factor: float = 7.0      # ... and more than this many times its frame-to-frame jitter
    contact_min_frames: int = 3           # a contact carries interaction only if it lasts this many frames ...
    contact_gap_frames: int = 1           # ... consecutive but for gaps of at most this many frames (0: strictly)
    support_label: str = "table"          # perceived track whose plane anchors the depth source ("" = none)
    region_sigma_m: float = 0.004         # Gaussian that smooths the contact region over dst's points
    region_cutoff: float = 0.2            # region = dst points whose smoothed weight exceeds this
    voxel_m: float = 0.003                # point clouds are voxel-downsampled to this
    min_points: int = 15                  # fewer points than this: the object is not seen in that frame
    min_subtask_frames: int = 2           # a contact change must hold this long to split the video
    icp_max_distance_m: float = 0.01
    icp_iterations: int = 40
    retrieval_frames: int = 5             # frames (most points first) whose embeddings vote on the shape
    key_frames: int = 3                   # frames drawn in the report's graph pictures

    def builds(self) -> list["GraphConfig"]:
        """The configs the stage builds: its source, then the comparison source if any."""
        other = [replace(self, source=self.compare_source, compare_source="")] if self.compare_source else []
        return [self] + other

    def __post_init__(self) -> None:
        if self.compare_source == self.source:
            raise ValueError(f"compare_source must differ from source ({self.source!r}) or be ''")
        if not (1 <= self.levels <= 8):
            raise ValueError(f"levels must lie in [1, 8], got {self.levels}")
        for name in ("contact_threshold_m", "motion_threshold_m", "region_sigma_m", "voxel_m", "icp_max_distance_m"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"{name} must be positive and finite, got {v}")
        if not (0 < self.region_cutoff < 1):
            raise ValueError(f"region_cutoff must lie in (0, 1), got {self.region_cutoff}")
        if self.min_points < 4 or self.min_subtask_frames < 1 or self.retrieval_frames < 1 or self.key_frames < 1:
            raise ValueError("min_points >= 4, min_subtask_frames >= 1, retrieval_frames >= 1, key_frames >= 1")
        if not (self.contact_threshold_px >= 0 and math.isfinite(self.contact_threshold_px)):
            raise ValueError(f"contact_threshold_px must be >= 0 and finite, got {self.contact_threshold_px}")
        if not (self.motion_noise_factor >= 0 and math.isfinite(self.motion_noise_factor)) or self.contact_min_frames < 1:
            raise ValueError(f"motion_noise_factor must be >= 0 and contact_min_frames >= 1, got "
                             f"{self.motion_noise_factor}, {self.contact_min_frames}")
        if self.contact_gap_frames < 0:
            raise ValueError(f"contact_gap_frames must be >= 0, got {self.contact_gap_frames}")
