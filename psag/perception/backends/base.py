"""The small interface every perception backend implements, and what it is given and returns.

A backend sees one video (decoded RGB frames, the calibration's intrinsics, the prompt's categories;
the corpus folder only for the oracle, which reads ground truth) and returns, per frame, a metric depth map and a list of
detections with masks. Detections carry no identities: the tracker associates them across frames.
"""
from __future__ import annotations

import pathlib
from dataclasses import dataclass, field
from typing import Protocol, Sequence

import numpy as np


@dataclass(frozen=True)
class VideoInput:
    video_id: str
    frames: tuple[np.ndarray, ...]        # (H, W, 3) uint8 RGB each
    K: np.ndarray                         # 3x3 pinhole intrinsics (calibration, px)
    labels: tuple[str, ...]               # prompt phrases, e.g. ("board", "cucumber", "hand")
    fps: float
    source_dir: pathlib.Path | None = None  # the corpus folder of the video (ground truth for the oracle alone)

    @property
    def shape(self) -> tuple[int, int]:
        return self.frames[0].shape[:2]


@dataclass
class Detection:
    label: str
    score: float
    mask: np.ndarray                      # (H, W) bool

    @property
    def box(self) -> tuple[int, int, int, int]:
        """x0, y0, x1, y1 (inclusive-exclusive) of the mask."""
        ys, xs = np.nonzero(self.mask)
        if len(xs) == 0:
            return (0, 0, 0, 0)
        return (int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1)


@dataclass
class FramePercept:
    depth: np.ndarray                     # (H, W) float32, metres along the optical axis
    detections: list[Detection] = field(default_factory=list)


class Backend(Protocol):
    name: str
    # reads_ground_truth = True (the oracle alone): handed VideoInput.source_dir; every other backend
    # gets source_dir None, so it can only perceive

    def perceive(self, video: VideoInput, progress: bool = True) -> list[FramePercept]:
        """One FramePercept per frame of `video`."""
        ...


def check_output(video: VideoInput, out: Sequence[FramePercept], backend: str) -> list[FramePercept]:
    """The backend's output checked against the contract (shapes, dtypes, finite positive depth)."""
    h, w = video.shape
    if len(out) != len(video.frames):
        raise RuntimeError(f"backend {backend}: {len(out)} frames returned for {len(video.frames)}")
    for t, fp in enumerate(out):
        fp.depth = np.asarray(fp.depth, np.float32)
        if fp.depth.shape != (h, w):
            raise RuntimeError(f"backend {backend}: frame {t} depth shape {fp.depth.shape}, expected {(h, w)}")
        if not np.all(np.isfinite(fp.depth)) or fp.depth.min() <= 0:
            raise RuntimeError(f"backend {backend}: frame {t} depth has non-finite or non-positive values")
        for d in fp.detections:
            if d.mask.shape != (h, w) or d.mask.dtype != bool:
                raise RuntimeError(f"backend {backend}: frame {t} mask of {d.label!r} is not a ({h}, {w}) bool array")
            if d.label not in video.labels:
                raise RuntimeError(f"backend {backend}: frame {t} label {d.label!r} is not in the prompt")
    return list(out)
