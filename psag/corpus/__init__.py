"""The embedded synthetic demonstration corpus: five simulated, rendered tasks with ground truth.

Interface to the spine (flows/corpus.py): CorpusConfig, list_videos, video_params, video_inputs,
run_video, summarize, write_manifest, CorpusError. Scene specs live in psag/corpus/scenes/
(demonstrations) and psag/corpus/scenes/test/ (novel test instances); see psag.corpus.scene.
"""
from psag.corpus.config import CorpusConfig
from psag.corpus.errors import CorpusError
from psag.corpus.stage import list_videos, run_video, summarize, video_inputs, video_params, write_manifest

__all__ = ["CorpusConfig", "CorpusError", "list_videos", "run_video", "summarize", "video_inputs",
           "video_params", "write_manifest"]
