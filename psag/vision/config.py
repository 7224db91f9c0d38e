"""VisionConfig: the `vision` section of params.yaml (the helper stage of perceive) after the profile.

The procedurally randomised training scenes (how many, their seeds, the network's working size, how
far they must stay from every corpus scene) and the two small U-Nets trained on them on the CPU.
"""
from __future__ import annotations

from dataclasses import dataclass

from psag.config import output_path


@dataclass(frozen=True)
class DatasetConfig:
    scenes: int = 200             # training layouts
    val_scenes: int = 15          # held-out layouts of the same distribution, other seeds
    views: int = 4                # camera views (images) of every layout
    seed: int = 104729            # scene seeds start here; the corpus uses small seeds
    width: int = 160              # the networks' working size: videos are resized to this width
    height: int = 120
    supersample: int = 2          # rendered at this many times the working size, then area-averaged
    hfov_deg: tuple[float, float] = (40.0, 70.0)         # horizontal field of view range (the focal length varies)
    near_copy_layout_m: float = 0.05       # a scene whose kinds match a corpus scene's with every object
    near_copy_camera_m: float = 0.08       # and the camera within these distances is refused

    def __post_init__(self) -> None:
        if self.scenes < 1 or self.val_scenes < 1 or self.views < 1 or self.width < 16 or self.height < 16 or self.supersample < 1:
            raise ValueError("dataset.scenes, val_scenes, views >= 1, width, height >= 16, supersample >= 1")
        if not (len(self.hfov_deg) == 2 and 10 < self.hfov_deg[0] <= self.hfov_deg[1] < 120):
            raise ValueError(f"dataset.hfov_deg must be [lo, hi] within (10, 120), got {self.hfov_deg}")


@dataclass(frozen=True)
class NetsConfig:
    depth_channels: tuple[int, ...] = (16, 32, 64, 96)   # U-Net widths per level (after a stride-2 stem)
    seg_channels: tuple[int, ...] = (16, 32, 64, 96)

    def __post_init__(self) -> None:
        if len(self.depth_channels) < 2 or len(self.seg_channels) < 2:
            raise ValueError("nets.*_channels need at least two levels")


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 6
    batch: int = 8
    lr: float = 2.0e-3
    offset_weight: float = 1.0    # instance centre offsets against the semantic cross-entropy
    seed: int = 0
    threads: int = 1              # torch threads (the machine is shared)

    def __post_init__(self) -> None:
        if self.epochs < 1 or self.batch < 1 or self.lr <= 0 or self.threads < 1:
            raise ValueError("train.epochs, batch, threads >= 1 and lr > 0")


@dataclass(frozen=True)
class GroupConfig:
    """How semantic pixels become instances (centre votes); used in validation and by the backend."""
    min_area_frac: float = 0.0004  # an instance smaller than this share of the image is dropped
    min_prob: float = 0.4          # pixels whose class probability is below this belong to nothing
    peak_radius_px: float = 6.0    # centre votes closer than this (working pixels) are one instance
    merge_spread: float = 1.5      # vote groups closer than this times the sum of their spreads are one instance


@dataclass(frozen=True)
class VisionConfig:
    dir: str = output_path("data/vision/default")   # the stage's output folder (one per profile), read by perceive
    dataset: DatasetConfig = DatasetConfig()
    nets: NetsConfig = NetsConfig()
    train: TrainConfig = TrainConfig()
    group: GroupConfig = GroupConfig()
