"""Warp start-up: the kernel cache lives inside the checkout, so a fresh clone compiles once."""
from __future__ import annotations

import os
from pathlib import Path

_ready = False


def cache_dir() -> Path:
    env = os.environ.get("PSAG_WARP_CACHE")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / ".cache" / "warp"


def ensure_warp() -> None:
    global _ready
    if _ready:
        return
    import warp as wp

    path = cache_dir()
    path.mkdir(parents=True, exist_ok=True)
    wp.config.kernel_cache_dir = str(path)
    wp.config.quiet = True  # warp 1.0.x
    if hasattr(wp.config, "log_level"):
        wp.config.log_level = 30  # warp 1.1x: warnings only
    wp.init()
    _ready = True
