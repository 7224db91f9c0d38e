"""Reading one corpus video for perception: what a user gives for it, and nothing else.

The frames of its video file, the intrinsics of its calibration.yaml and the categories of its
prompt.txt (or of a perceive.prompts override), through psag.corpus.reader; clear errors when unusable.
"""
from __future__ import annotations

import pathlib

import numpy as np

from psag.corpus.prompt import parse_prompt
from psag.perception.backends.base import VideoInput
from psag.perception.errors import PerceptionError

__all__ = ["parse_prompt", "read_frames", "read_video"]


def _as_perception_error(read):
    from psag.contracts import ContractError
    from psag.corpus.errors import CorpusError
    try:
        return read()
    except (CorpusError, ContractError) as exc:
        raise PerceptionError(str(exc)) from None


def read_frames(path: pathlib.Path, video_id: str) -> list[np.ndarray]:
    """Every decodable frame of the video file as RGB uint8 (perception needs at least 2)."""
    from psag.corpus.errors import CorpusError
    from psag.corpus.videofile import read_rgb
    try:
        frames = read_rgb(path)
    except CorpusError as exc:
        raise PerceptionError(f"video {video_id!r}: {exc}") from None
    if len(frames) < 2:
        raise PerceptionError(f"video {video_id!r}: {path} has {len(frames)} decodable frame; perception needs "
                              "at least 2")
    return frames


def read_video(video_dir: str | pathlib.Path, video_id: str, prompt_override: str | None = None) -> VideoInput:
    """The frames, calibration and prompt of a corpus video (read through psag.corpus.reader)."""
    from psag.corpus.reader import CorpusVideo
    video = CorpusVideo(video_dir, video_id)
    frames = read_frames(video.video_path, video_id)
    prompt = prompt_override if prompt_override is not None else _as_perception_error(lambda: video.prompt)
    labels = parse_prompt(prompt)
    if not labels:
        raise PerceptionError(f"video {video_id!r}: the prompt {prompt!r} names no object")
    calibration = _as_perception_error(video.calibration)
    h, w = frames[0].shape[:2]
    _as_perception_error(lambda: calibration.check_size(w, h, f"video {video_id!r}: {video.video_path}"))
    fps = _as_perception_error(video.fps)
    return VideoInput(video_id, tuple(frames), calibration.K, labels, fps, video.folder)
