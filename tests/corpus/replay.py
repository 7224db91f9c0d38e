"""A deterministic stand-in for a perceiving backend (the `learned` backend's interface): it replays
per-frame percepts recorded beforehand, for a video of the same frame count and size, and checks
that it was handed the calibration's intrinsics and the prompt's categories, as any backend is.

Tests record the oracle's output while the video still has its ground truth, then remove the
ground truth and register this class (`BACKENDS["replay"]`), so everything after perception runs
as it would on a user's video.
"""
from __future__ import annotations

import copy

import numpy as np

RECORDED: dict = {}     # "frames": list[FramePercept], "K": 3x3, "labels": tuple, "shape": (T, H, W)


class ReplayBackend:
    name = "replay"

    def __init__(self, cfg):
        self.cfg = cfg

    def perceive(self, video, progress: bool = True):
        assert (len(video.frames), *video.shape) == RECORDED["shape"], "not the recorded video"
        assert np.allclose(video.K, RECORDED["K"]), "the intrinsics are not the calibration's"
        assert video.labels == RECORDED["labels"], "the categories are not the prompt's"
        return copy.deepcopy(RECORDED["frames"])
