"""Warp start-up: the kernel cache lives inside the checkout, so a fresh clone compiles once.

On a machine without an NVIDIA driver, warp's native library prints "Warp CUDA warning: Could not
find or load the NVIDIA CUDA driver" on every start although CPU runs are what is meant; that one
line is dropped (fd 2 is read around wp.init, the rest of it is passed on). Warp has no setting for it.
"""
from __future__ import annotations

import contextlib
import os
import sys
import tempfile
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
    with _native_stderr_without(NO_DRIVER):
        wp.init()
    _ready = True


NO_DRIVER = "Could not find or load the NVIDIA CUDA driver"


@contextlib.contextmanager
def _native_stderr_without(text: str):
    """Lines written to fd 2 inside the block (native code included), passed on but those containing `text`."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            kept = [line for line in tmp.read().decode(errors="replace").splitlines(keepends=True) if text not in line]
            sys.stderr.write("".join(kept))
            sys.stderr.flush()
