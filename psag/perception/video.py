"""Reading one corpus video for perception: frames, intrinsics, prompt (clear errors when unusable)."""
from __future__ import annotations

import json
import pathlib
import re

import cv2
import numpy as np

from psag import contracts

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


def read_intrinsics(video_dir: pathlib.Path, meta: dict, video_id: str) -> np.ndarray:
    """The camera calibration: meta.json's `intrinsics` (3x3) if given, else the corpus camera's."""
    if "intrinsics" in meta:
        return np.asarray(meta["intrinsics"], float).reshape(3, 3)
    try:
        return np.asarray(contracts.read_frames(video_dir / "gt.zarr", "intrinsics")[0], float)
    except contracts.ContractError as exc:
        raise PerceptionError(f"video {video_id!r}: no intrinsics (neither meta.json 'intrinsics' "
                              f"nor a usable {video_dir / 'gt.zarr'}: {exc})") from None


def read_video(video_dir: str | pathlib.Path, video_id: str, prompt_override: str | None = None) -> VideoInput:
    video_dir = pathlib.Path(video_dir)
    meta_path = video_dir / "meta.json"
    if not meta_path.is_file():
        raise PerceptionError(f"video {video_id!r}: no meta.json in {video_dir} (render the corpus first)")
    try:
        meta = json.loads(meta_path.read_text())
    except json.JSONDecodeError as exc:
        raise PerceptionError(f"video {video_id!r}: {meta_path} is not valid JSON ({exc})") from None
    frames = read_frames(video_dir / "video.mp4", video_id)
    prompt = prompt_override if prompt_override is not None else meta.get("prompt", "")
    labels = parse_prompt(prompt)
    if not labels:
        raise PerceptionError(f"video {video_id!r}: the prompt {prompt!r} names no object")
    K = read_intrinsics(video_dir, meta, video_id)
    return VideoInput(video_id, tuple(frames), K, labels, float(meta.get("fps", 10.0)), video_dir)
