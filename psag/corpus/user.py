"""A user's own video in the corpus: `psag ingest` checks it and files it under videos/<id>/, the
corpus stage imports it into data/corpus/<id>/ as a video without ground truth.

videos/<id>/ holds video.mp4, calibration.yaml (psag.corpus.calibration) and prompt.txt
(psag.corpus.prompt). Both steps check the same things, so a folder put there by hand fails alone,
at the corpus stage, with the same message: a file that is not a video or has no frames, a
calibration that is unreadable or for another image size, a prompt without a known category or
without the hand.
"""
from __future__ import annotations

import pathlib
import shutil
import tempfile

import cv2
import numpy as np

from psag.contracts import write_json
from psag.corpus.calibration import CALIBRATION_FILE, Calibration, read_calibration, write_calibration
from psag.corpus.errors import CorpusError
from psag.corpus.prompt import PROMPT_FILE, check_prompt, read_prompt, write_prompt
from psag.corpus.reader import USER_VIDEOS, VIDEO_FILE
from psag.corpus.videofile import VideoInfo, probe, read_rgb
from psag.stage import check_id


def check_inputs(video: pathlib.Path, calibration: Calibration, prompt: str) -> tuple[VideoInfo, tuple[str, ...]]:
    """The video's frame count, fps and size and the prompt's categories, or a CorpusError naming the
    file and the problem."""
    info = probe(video)
    calibration.check_size(info.width, info.height, str(video))
    return info, check_prompt(prompt, f"{video} (prompt)")


def _store_video(src: pathlib.Path, dst: pathlib.Path, fps: float) -> None:
    """The video's bytes where it is an MP4 already, else its frames re-encoded as MP4 (mp4v)."""
    if src.suffix.lower() == ".mp4":
        shutil.copyfile(src, dst)
        return
    frames = read_rgb(src)
    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(dst), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    for f in frames:
        writer.write(np.ascontiguousarray(f[..., ::-1]))
    writer.release()


def ingest(video: str | pathlib.Path, prompt: str, intrinsics: str | pathlib.Path, root: pathlib.Path,
           name: str | None = None, taken: set[str] = frozenset()) -> pathlib.Path:
    """File a user's video under <root>/videos/<name>/ (name: the file's stem by default) after checking
    it; `taken` are ids already in use (the rendered videos). Returns the folder."""
    video = pathlib.Path(video)
    vid = name if name is not None else video.stem
    try:
        check_id(vid, "video id")
    except ValueError as exc:
        raise CorpusError(f"{video}: {exc}; choose one with --name") from None
    calibration = read_calibration(intrinsics)
    info, labels = check_inputs(video, calibration, prompt)
    dest = pathlib.Path(root) / USER_VIDEOS / vid
    if vid in taken or dest.exists():
        where = "a corpus.videos entry of params.yaml" if vid in taken else str(dest)
        raise CorpusError(f"{video}: the video id {vid!r} is taken ({where}); choose another with --name")
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=dest.parent, prefix=f".{vid}.") as tmp:
        staged = pathlib.Path(tmp) / vid
        staged.mkdir()
        _store_video(video, staged / VIDEO_FILE, info.fps)
        write_calibration(staged / CALIBRATION_FILE, calibration.K, calibration.width, calibration.height)
        write_prompt(staged / PROMPT_FILE, labels)
        staged.rename(dest)
    return dest


def import_video(src: pathlib.Path, video_id: str, out_dir: pathlib.Path) -> dict[str, str]:
    """The corpus stage's item for a user's video: check videos/<id>/ again, copy its three files into
    out_dir and write meta.json (what the video file tells; no ground truth)."""
    src = pathlib.Path(src)
    try:
        calibration = read_calibration(src / CALIBRATION_FILE)
        info, labels = check_inputs(src / VIDEO_FILE, calibration, read_prompt(src / PROMPT_FILE))
    except CorpusError as exc:
        raise CorpusError(f"video {video_id!r}: {exc}") from None
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {}
    for key, fname in (("video", VIDEO_FILE), ("calibration", CALIBRATION_FILE), ("prompt", PROMPT_FILE)):
        shutil.copyfile(src / fname, out_dir / fname)
        paths[key] = str(out_dir / fname)
    meta = {"video": video_id, "source": "user", "ground_truth": False, "fps": info.fps, "frames": info.frames,
            "width": info.width, "height": info.height, "categories": list(labels)}
    write_json(out_dir / "meta.json", meta)
    paths["meta"] = str(out_dir / "meta.json")
    return paths
