"""Reading the corpus stage's output: what other stages may know of a corpus video.

corpus_config / corpus_videos: the corpus section of a workspace and its video ids (every per-video
stage's items). CorpusVideo(folder): the video, its calibration, prompt and meta; the ground truth
only through the explicit `.ground_truth()` accessor, which evaluation modules alone call.
"""
from __future__ import annotations

from psag.corpus.config import CorpusConfig
from psag.stage import Workspace


def corpus_config(ws: Workspace) -> CorpusConfig:
    return ws.config("corpus", CorpusConfig)


def corpus_videos(ws: Workspace) -> list[str]:
    """The corpus's video ids, in order: the items of every per-video stage."""
    return sorted(corpus_config(ws).videos)
