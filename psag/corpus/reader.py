"""Reading the corpus stage's output: what other stages may know of a corpus video.

corpus_config / corpus_videos: the corpus section of a workspace and its video ids (every per-video
stage's items: the rendered ones of corpus.videos and the users' under videos/). CorpusVideo(folder):
what a user gives for a video (the video file, its calibration.yaml, its prompt.txt) and meta.json;
the ground truth only through the explicit `.ground_truth()` accessor, which evaluation modules alone
(and the oracle perception backend, which corrupts it) call.
"""
from __future__ import annotations

import functools
import os
import pathlib

import numpy as np

from psag.contracts import ContractError
from psag.contracts.atomic import read_json
from psag.contracts.frames import open_frames, read_attrs, read_frames
from psag.corpus.calibration import CALIBRATION_FILE, Calibration, read_calibration
from psag.corpus.config import CorpusConfig
from psag.corpus.errors import CorpusError
from psag.corpus.prompt import PROMPT_FILE, read_prompt
from psag.stage import Workspace

GT_STORE = "gt.zarr"   # the ground-truth store of a corpus video (written by psag.corpus.io)
VIDEO_FILE = "video.mp4"
USER_VIDEOS = "videos"  # a workspace's users' videos: videos/<id>/{video.mp4, calibration.yaml, prompt.txt}


def corpus_config(ws: Workspace) -> CorpusConfig:
    return ws.config("corpus", CorpusConfig)


def user_videos(ws: Workspace) -> list[str]:
    """Ids of the users' videos (folders of <root>/videos holding a video file; `psag ingest` adds them)."""
    root = ws.root / USER_VIDEOS
    return sorted(p.name for p in root.iterdir() if (p / VIDEO_FILE).is_file()) if root.is_dir() else []


def corpus_videos(ws: Workspace) -> list[str]:
    """The corpus's video ids, in order: the items of every per-video stage (rendered and users')."""
    rendered, users = set(corpus_config(ws).videos), set(user_videos(ws))
    both = sorted(rendered & users)
    if both:
        raise CorpusError(f"video ids {both} name both a corpus.videos entry of params.yaml and a user's video "
                          f"in {ws.root / USER_VIDEOS}; rename one of them")
    return sorted(rendered | users)


class CorpusVideo:
    """One corpus video folder (data/corpus/<video>/, written by psag.corpus.stage and io).

    What any stage may read: the video file, calibration.yaml (intrinsics, image size), prompt.txt
    (the categories to look for) and meta.json. The ground truth (gt.zarr, the true PSAG tables, the
    wrench; a user's video has none) only through `.ground_truth()`, which evaluation modules alone call.
    """

    def __init__(self, folder: str | os.PathLike, video_id: str | None = None):
        self.folder = pathlib.Path(folder)
        self.id = video_id or self.folder.name
        self._meta: dict | None = None

    def __repr__(self) -> str:
        return f"CorpusVideo({str(self.folder)!r})"

    @property
    def video_path(self) -> pathlib.Path:
        return self.folder / VIDEO_FILE

    @property
    def meta_path(self) -> pathlib.Path:
        return self.folder / "meta.json"

    @property
    def calibration_path(self) -> pathlib.Path:
        return self.folder / CALIBRATION_FILE

    @property
    def prompt_path(self) -> pathlib.Path:
        return self.folder / PROMPT_FILE

    @property
    def meta(self) -> dict:
        if self._meta is None:
            if not self.meta_path.is_file():
                raise CorpusError(f"video {self.id!r}: no meta.json in {self.folder} (run the corpus stage first)")
            try:
                self._meta = read_json(self.meta_path)
            except ContractError as exc:
                raise CorpusError(f"video {self.id!r}: {exc}") from None
        return self._meta

    @property
    def prompt(self) -> str:
        """The prompt's text (prompt.txt), e.g. 'knife. avocado. hand. table.'."""
        try:
            return read_prompt(self.prompt_path)
        except CorpusError as exc:
            raise CorpusError(f"video {self.id!r}: {exc}") from None

    @property
    def has_ground_truth(self) -> bool:
        return (self.folder / GT_STORE).is_dir()

    def calibration(self) -> Calibration:
        """The camera's intrinsics and image size (calibration.yaml)."""
        try:
            return read_calibration(self.calibration_path)
        except CorpusError as exc:
            raise CorpusError(f"video {self.id!r}: {exc}") from None

    @functools.cached_property
    def _info(self):
        from psag.corpus.videofile import probe
        try:
            return probe(self.video_path)
        except CorpusError as exc:
            raise CorpusError(f"video {self.id!r}: {exc}") from None

    def fps(self) -> float:
        """Frames per second as the video file's container gives them."""
        return self._info.fps

    def frame_count(self) -> int | None:
        """How many frames the video file decodes to (None where there is no video file)."""
        return self._info.frames if self.video_path.is_file() else None

    def times(self) -> np.ndarray:
        """Frame times in seconds (frame / fps)."""
        return np.arange(self._info.frames) / self._info.fps

    def ground_truth(self) -> "GroundTruthStore":
        """The ground truth of the video, for evaluation only (a grep for this call is the audit)."""
        if not self.has_ground_truth:
            raise CorpusError(f"video {self.id!r}: no ground truth at {self.folder / GT_STORE}")
        return GroundTruthStore(self.folder, self.id)


class GroundTruthStore:
    """A corpus video's ground truth (layout: psag/corpus/io.py): the frame arrays of gt.zarr
    (depth, instance, intrinsics, world_from_camera, particles, particle_instance), its attributes,
    and the true PSAG tables (nodes, edges) and wrench."""

    def __init__(self, folder: pathlib.Path, video_id: str):
        self.folder, self.id = folder, video_id
        self.path = folder / GT_STORE

    @property
    def attrs(self) -> dict:
        return read_attrs(self.path)

    def labels(self) -> dict[int, str]:
        """Instance id -> node name (0, the room, included)."""
        return {int(k): v for k, v in self.attrs["labels"].items()}

    def frames(self, name: str, dims: tuple[str, ...] | None = None):
        """A frame array of the store, its layout checked (psag.contracts.frames)."""
        return open_frames(self.path, name, dims)

    def array(self, name: str, dims: tuple[str, ...] | None = None) -> np.ndarray:
        """A whole frame array, every chunk checked against its checksum (psag.contracts.read_frames)."""
        return read_frames(self.path, name, dims)

    @property
    def nodes_path(self) -> pathlib.Path:
        return self.folder / "nodes.parquet"

    @property
    def edges_path(self) -> pathlib.Path:
        return self.folder / "edges.parquet"

    @property
    def wrench_path(self) -> pathlib.Path:
        return self.folder / "wrench.parquet"

    def nodes(self) -> list[dict]:
        from psag.contracts import NODES
        return NODES.read(self.nodes_path).to_pylist()

    def edges(self) -> list[dict]:
        from psag.contracts import EDGES
        return EDGES.read(self.edges_path).to_pylist()
