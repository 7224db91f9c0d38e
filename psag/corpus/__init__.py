"""The embedded synthetic demonstration corpus: five simulated, rendered tasks with ground truth.

The stage is psag.corpus.stage (STAGE, run_video, summarize, write_manifest); other stages read a
corpus video through psag.corpus.reader. Scene specs live in psag/corpus/scenes/ (demonstrations)
and psag/corpus/scenes/test/ (novel test instances); see psag.corpus.scene. Nothing heavy is
imported here, so a stage that reads the corpus does not depend on the renderer's code.
"""
from psag.corpus.config import CorpusConfig
from psag.corpus.errors import CorpusError

__all__ = ["CorpusConfig", "CorpusError"]
