"""Reading one corpus video for perception: frames, intrinsics, prompt (clear errors when unusable)."""
from __future__ import annotations

import pathlib
import re

import cv2
import numpy as np

from psag.perception.backends.base import VideoInput
from psag.perception.errors import PerceptionError


def read_frames(path: pathlib.Path, video_id: str) -> list[np.ndarray]:
    """Every decodable frame of the video file as RGB uint8."""
    if not path.is_file():
        raise PerceptionError(f"video {video_id!r}: no video file at {path}")
    if path.stat().st_size == 0:
        raise PerceptionError(f"video {video_id!r}: {path} is empty (0 bytes)")
    cap = cv2.VideoCapture(str(path))
    frames = []
    try:
        while True:
            ok, bgr = cap.read()
            if not ok:
                break
            frames.append(np.ascontiguousarray(bgr[..., ::-1]))
    finally:
        cap.release()
    if len(frames) < 2:
        raise PerceptionError(f"video {video_id!r}: {path} is corrupt or too short "
                              f"({len(frames)} decodable frames; perception needs at least 2)")
    return frames


def parse_prompt(prompt: str) -> tuple[str, ...]:
    """Grounding-DINO-style prompt 'board. cucumber. hand.' -> ('board', 'cucumber', 'hand')."""
    labels = []
    for part in re.split(r"[.,;\n]", prompt):
        p = part.strip().lower()
        if p and p not in labels:
            labels.append(p)
    return tuple(labels)


def _as_perception_error(read):
    from psag.contracts import ContractError
    from psag.corpus.errors import CorpusError
    try:
        return read()
    except (CorpusError, ContractError) as exc:
        raise PerceptionError(str(exc)) from None


def read_video(video_dir: str | pathlib.Path, video_id: str, prompt_override: str | None = None) -> VideoInput:
    """The frames, calibration and prompt of a corpus video (read through psag.corpus.reader)."""
    from psag.corpus.reader import CorpusVideo
    video = CorpusVideo(video_dir, video_id)
    meta = _as_perception_error(lambda: video.meta)
    frames = read_frames(video.video_path, video_id)
    prompt = prompt_override if prompt_override is not None else meta.get("prompt", "")
    labels = parse_prompt(prompt)
    if not labels:
        raise PerceptionError(f"video {video_id!r}: the prompt {prompt!r} names no object")
    K = _as_perception_error(video.calibration)
    return VideoInput(video_id, tuple(frames), K, labels, float(meta.get("fps", 10.0)), video.folder)
