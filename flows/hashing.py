"""Content hashes behind the per-video cache key (no Prefect here: plain, testable functions)."""
from __future__ import annotations

import hashlib
import json
import os
import pathlib
from typing import Any, Iterable

_SKIP_DIRS = {"__pycache__", ".pytest_cache"}
_SKIP_SUFFIXES = {".pyc", ".pyo"}


def _hash_file(path: pathlib.Path, h) -> None:
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)


def _files(path: pathlib.Path) -> list[pathlib.Path]:
    out = []
    for root, dirs, files in os.walk(path):
        dirs[:] = sorted(d for d in dirs if d not in _SKIP_DIRS)
        out += [pathlib.Path(root, f) for f in sorted(files) if pathlib.Path(f).suffix not in _SKIP_SUFFIXES]
    return out


def content_hash(path: str | os.PathLike) -> str:
    """sha256 of a file's bytes, or of a folder's files (relative names and bytes, in sorted order)."""
    path = pathlib.Path(path)
    h = hashlib.sha256()
    if path.is_file():
        _hash_file(path, h)
    elif path.is_dir():
        for f in _files(path):
            h.update(f.relative_to(path).as_posix().encode() + b"\0")
            _hash_file(f, h)
            h.update(b"\0")
    else:
        raise FileNotFoundError(f"cannot hash {path}: no such file or folder")
    return h.hexdigest()


def code_version(paths: Iterable[str | os.PathLike], root: str | os.PathLike) -> str:
    """One hash over the source files of a stage's packages (what Prefect's TASK_SOURCE misses)."""
    root = pathlib.Path(root)
    h = hashlib.sha256()
    for p in sorted(pathlib.Path(root, p) for p in paths):
        if not p.exists():
            raise FileNotFoundError(f"code path {p} of the stage does not exist")
        h.update(p.relative_to(root).as_posix().encode() + b"\0" + content_hash(p).encode())
    return h.hexdigest()


def canonical_json(obj: Any, what: str) -> str:
    try:
        return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} is not plain JSON data ({exc})") from None


def item_key(stage: str, item: str, params: Any, inputs: dict[str, str], code: str, out_dir: str) -> str:
    """The cache key of one item of a stage: its params slice, input contents, code and output place."""
    payload = {"stage": stage, "item": item, "params": params, "inputs": inputs, "code": code,
               "out_dir": out_dir}
    return f"{stage}-{item}-" + hashlib.sha256(
        canonical_json(payload, f"params of {stage} item {item!r}").encode()).hexdigest()[:32]
