"""Stage `perceive`: per frame metric depth, prompted detection, instance masks, DIS flow, tracks.

Backends (registry in psag.perception.backends, chosen by `perceive.backend`): `synthetic` (corpus
ground truth through an error model) and `models` (ZoeDepth, Grounding DINO, SAM from local weights).
"""
from psag.perception.config import PerceiveConfig
from psag.perception.errors import PerceptionError
from psag.perception.stage import Percept, run, run_video, write_percept

__all__ = ["PerceiveConfig", "PerceptionError", "Percept", "run", "run_video", "write_percept"]
