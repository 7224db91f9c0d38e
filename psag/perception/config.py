"""PerceiveConfig: the `perceive` section of params.yaml after the profile is applied.

`backend` picks an entry of the backend registry (psag.perception.backends): `oracle` passes the
corpus ground truth through the error model below (an upper bound; a video without ground truth is
refused); `models` runs ZoeDepth, Grounding DINO and SAM from a local weights folder. Flow (OpenCV DIS) and the tracker are the same for every backend.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from psag.perception.backends.learned import LearnedConfig


@dataclass(frozen=True)
class DepthErrorConfig:
    # per-frame scale drift: log-scale is a smooth random walk with this std (and this correlation time)
    scale_sigma: float = 0.08
    scale_corr_frames: float = 2.0
    shift_sigma_m: float = 0.02           # per-frame additive shift (std), same time correlation
    # smooth low-frequency distortion: a random field on a coarse grid, bicubic-upsampled, multiplicative
    distortion_sigma: float = 0.04
    distortion_cells: int = 5             # control cells per image side (finer than the depth correction)
    distortion_drift: float = 0.1         # 0 = one field for the video, 1 = a new field every frame
    noise_sigma: float = 0.01             # relative per-pixel noise (std)
    edge_blur_px: float = 1.0             # blur across depth edges (monocular nets smear boundaries)

    def __post_init__(self) -> None:
        for name in ("scale_sigma", "shift_sigma_m", "distortion_sigma", "noise_sigma", "edge_blur_px"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"depth_error.{name} must be finite and >= 0, got {v}")
        if self.scale_corr_frames <= 0:
            raise ValueError("depth_error.scale_corr_frames must be > 0")
        if self.distortion_cells < 2:
            raise ValueError("depth_error.distortion_cells must be >= 2")
        if not (0.0 <= self.distortion_drift <= 1.0):
            raise ValueError("depth_error.distortion_drift must lie in [0, 1]")


@dataclass(frozen=True)
class DetectionErrorConfig:
    boundary_jitter_px: float = 1.0       # amplitude of the smooth random offset of mask boundaries
    miss_rate: float = 0.08               # probability that an object is not detected in a frame
    spurious_rate: float = 0.15           # expected spurious detections per frame
    spurious_size_px: float = 6.0         # radius of a spurious blob
    score_mean: float = 0.8               # detection confidence of true objects (spurious ones score lower)
    min_area_px: int = 4                  # objects smaller than this in a frame are not detected

    def __post_init__(self) -> None:
        if not (0.0 <= self.miss_rate < 1.0):
            raise ValueError("detection_error.miss_rate must lie in [0, 1)")
        if self.spurious_rate < 0 or self.boundary_jitter_px < 0 or self.spurious_size_px <= 0:
            raise ValueError("detection_error: rates and sizes must be >= 0")
        if not (0.0 < self.score_mean <= 1.0):
            raise ValueError("detection_error.score_mean must lie in (0, 1]")


@dataclass(frozen=True)
class OracleConfig:
    seed: int = 0
    depth_error: DepthErrorConfig = DepthErrorConfig()
    detection_error: DetectionErrorConfig = DetectionErrorConfig()


@dataclass(frozen=True)
class ModelsConfig:
    weights_dir: str = "models"           # holds zoedepth/, grounding_dino/, sam/ (from_pretrained folders)
    device: str = "cpu"
    box_threshold: float = 0.3
    text_threshold: float = 0.25
    max_detections: int = 12

    def __post_init__(self) -> None:
        if not (0.0 < self.box_threshold < 1.0 and 0.0 < self.text_threshold < 1.0):
            raise ValueError("models.box_threshold/text_threshold must lie in (0, 1)")


@dataclass(frozen=True)
class FlowConfig:
    method: str = "dis"                   # OpenCV DIS
    preset: str = "medium"                # ultrafast | fast | medium
    fb_threshold_px: float = 1.0          # forward-backward consistency: |f + b(x + f)| below this

    def __post_init__(self) -> None:
        if self.method != "dis":
            raise ValueError(f"flow.method: only 'dis' is available, got {self.method!r}")
        if self.preset not in ("ultrafast", "fast", "medium"):
            raise ValueError(f"flow.preset must be ultrafast, fast or medium, got {self.preset!r}")


@dataclass(frozen=True)
class TrackerConfig:
    min_iou: float = 0.3                  # a detection joins a track whose flow-warped mask it overlaps this much
    min_score: float = 0.35               # detections below this never start a track
    max_missed: int = 3                   # frames a track coasts on its flow-warped mask without a detection
    min_length: int = 3                   # tracks detected in fewer frames are dropped (spurious)
    gate_fraction: float = 0.15           # unmatched same-label pairs closer than this x image diagonal match

    def __post_init__(self) -> None:
        if not (0.0 < self.min_iou < 1.0):
            raise ValueError("tracker.min_iou must lie in (0, 1)")
        if self.max_missed < 0 or self.min_length < 1:
            raise ValueError("tracker.max_missed must be >= 0 and tracker.min_length >= 1")


@dataclass(frozen=True)
class PerceiveConfig:
    backend: str = "oracle"
    seed: int = 0                         # pinned before each video (torch, OpenCV; psag.determinism)
    prompts: dict[str, str] = field(default_factory=dict)   # per-video prompt overrides (else its prompt.txt)
    oracle: OracleConfig = OracleConfig()
    models: ModelsConfig = ModelsConfig()
    learned: LearnedConfig = LearnedConfig()   # the vision stage's networks (perceive.backend: learned)
    flow: FlowConfig = FlowConfig()
    tracker: TrackerConfig = TrackerConfig()
    report_frames: int = 4                # frames shown in reports/perceive/<video>.png

    def __post_init__(self) -> None:
        from psag.perception.backends import BACKENDS
        if self.backend not in BACKENDS:
            raise ValueError(f"backend: unknown {self.backend!r} (registered: {', '.join(sorted(BACKENDS))})")
        if self.report_frames < 1:
            raise ValueError("report_frames must be >= 1")
