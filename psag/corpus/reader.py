"""Reading the corpus stage's output: what other stages may know of a corpus video.

corpus_config / corpus_videos: the corpus section of a workspace and its video ids (every per-video
stage's items). CorpusVideo(folder): the video, its calibration, prompt and meta; the ground truth
only through the explicit `.ground_truth()` accessor, which evaluation modules alone call.
"""
from __future__ import annotations

import os
import pathlib

import numpy as np

from psag.contracts.atomic import read_json
from psag.contracts.errors import ContractError
from psag.contracts.frames import open_frames, read_attrs, read_frames
from psag.corpus.config import CorpusConfig
from psag.corpus.errors import CorpusError
from psag.stage import Workspace

GT_STORE = "gt.zarr"   # the ground-truth store of a corpus video (written by psag.corpus.io)


def corpus_config(ws: Workspace) -> CorpusConfig:
    return ws.config("corpus", CorpusConfig)


def corpus_videos(ws: Workspace) -> list[str]:
    """The corpus's video ids, in order: the items of every per-video stage."""
    return sorted(corpus_config(ws).videos)


class CorpusVideo:
    """One rendered corpus video (data/corpus/<video>/, written by psag.corpus.stage and io).

    What any stage may read: the video file, meta.json (prompt, fps, size), the calibration. The
    ground truth (gt.zarr, the true PSAG tables, the wrench) only through `.ground_truth()`, which
    evaluation modules (and the oracle perception backend that corrupts it) alone call.
    """

    def __init__(self, folder: str | os.PathLike, video_id: str | None = None):
        self.folder = pathlib.Path(folder)
        self.id = video_id or self.folder.name
        self._meta: dict | None = None

    def __repr__(self) -> str:
        return f"CorpusVideo({str(self.folder)!r})"

    @property
    def video_path(self) -> pathlib.Path:
        return self.folder / "video.mp4"

    @property
    def meta_path(self) -> pathlib.Path:
        return self.folder / "meta.json"

    @property
    def meta(self) -> dict:
        if self._meta is None:
            if not self.meta_path.is_file():
                raise CorpusError(f"video {self.id!r}: no meta.json in {self.folder} (render the corpus first)")
            try:
                self._meta = read_json(self.meta_path)
            except ContractError as exc:
                raise CorpusError(f"video {self.id!r}: {exc}") from None
        return self._meta

    @property
    def prompt(self) -> str:
        return self.meta.get("prompt", "")

    @property
    def has_ground_truth(self) -> bool:
        return (self.folder / GT_STORE).is_dir()

    def calibration(self) -> np.ndarray:
        """The camera's 3x3 intrinsics: meta.json's `intrinsics` if given, else the corpus camera's
        (the renderer's calibration, stored beside its ground truth; no ground-truth data is read)."""
        if "intrinsics" in self.meta:
            return np.asarray(self.meta["intrinsics"], float).reshape(3, 3)
        try:
            return np.asarray(read_frames(self.folder / GT_STORE, "intrinsics")[0], float)
        except ContractError as exc:
            raise CorpusError(f"video {self.id!r}: no intrinsics (neither meta.json 'intrinsics' "
                              f"nor a usable {self.folder / GT_STORE}: {exc})") from None

    def times(self) -> np.ndarray:
        """The frame times in seconds as the renderer stored them (empty where unknown)."""
        if not self.has_ground_truth:
            return np.zeros(0)
        return np.asarray(read_attrs(self.folder / GT_STORE).get("times_s", []), float)

    def fps(self) -> float:
        """Frames per second as the renderer stored them (1 where unknown)."""
        if not self.has_ground_truth:
            return 1.0
        return float(read_attrs(self.folder / GT_STORE).get("fps", 1.0))

    def frame_count(self) -> int | None:
        """How many frames the renderer wrote (None where its store is absent)."""
        if not (self.folder / GT_STORE / "depth").exists():
            return None
        return open_frames(self.folder / GT_STORE, "depth").shape[0]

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
