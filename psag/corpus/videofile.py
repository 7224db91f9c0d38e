"""A video file as OpenCV decodes it: its frames (RGB) and what its container says (fps, size).

Every error is a CorpusError naming the file and the problem: missing, empty, not a video, no frames.
"""
from __future__ import annotations

import pathlib
from dataclasses import dataclass

import cv2
import numpy as np

from psag.corpus.errors import CorpusError


@dataclass(frozen=True)
class VideoInfo:
    frames: int
    fps: float
    width: int
    height: int


def _open(path: pathlib.Path) -> cv2.VideoCapture:
    if not path.is_file():
        raise CorpusError(f"{path}: no such video file")
    if path.stat().st_size == 0:
        raise CorpusError(f"{path}: the file is empty (0 bytes), not a video")
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        cap.release()
        raise CorpusError(f"{path}: not a video (OpenCV finds no decodable video stream in it)")
    return cap


def read_rgb(path: str | pathlib.Path) -> list[np.ndarray]:
    """Every decodable frame as (H, W, 3) uint8 RGB; a file without any is an error naming it."""
    path = pathlib.Path(path)
    cap = _open(path)
    frames = []
    try:
        while True:
            ok, bgr = cap.read()
            if not ok:
                break
            frames.append(np.ascontiguousarray(bgr[..., ::-1]))
    finally:
        cap.release()
    if not frames:
        raise CorpusError(f"{path}: the video has no frames (none decodes)")
    return frames


def probe(path: str | pathlib.Path) -> VideoInfo:
    """Frame count (decoded, not the container's estimate), fps and size of a video file."""
    path = pathlib.Path(path)
    cap = _open(path)
    try:
        fps = float(cap.get(cv2.CAP_PROP_FPS))
        n, size = 0, None
        while True:
            ok, bgr = cap.read()
            if not ok:
                break
            n, size = n + 1, bgr.shape[:2]
    finally:
        cap.release()
    if n == 0:
        raise CorpusError(f"{path}: the video has no frames (none decodes)")
    if not (np.isfinite(fps) and fps > 0):
        raise CorpusError(f"{path}: the video's container gives no frame rate ({fps})")
    return VideoInfo(n, fps, int(size[1]), int(size[0]))
