"""Backend registry keyed by the name in params (`perceive.backend`); backends import lazily."""
from __future__ import annotations

import importlib

from .base import Backend, Detection, FramePercept, VideoInput, check_output

BACKENDS = {
    "oracle": "psag.perception.backends.oracle:OracleBackend",
    "models": "psag.perception.backends.models:ModelsBackend",
    "learned": "psag.perception.backends.learned:LearnedBackend",   # trained here by the vision stage
}


def make_backend(cfg) -> Backend:
    """The backend named by cfg.backend, built from its section of the config."""
    module, cls = BACKENDS[cfg.backend].split(":")
    return getattr(importlib.import_module(module), cls)(cfg)


__all__ = ["BACKENDS", "Backend", "Detection", "FramePercept", "VideoInput", "check_output", "make_backend"]
