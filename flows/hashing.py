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


def _files(path: pathlib.Path, exclude: frozenset = frozenset()) -> list[pathlib.Path]:
    out = []
    for root, dirs, files in os.walk(path):
        dirs[:] = sorted(d for d in dirs if d not in _SKIP_DIRS and pathlib.Path(root, d) not in exclude)
        out += [pathlib.Path(root, f) for f in sorted(files) if pathlib.Path(f).suffix not in _SKIP_SUFFIXES]
    return out


def content_hash(path: str | os.PathLike, exclude: Iterable[str | os.PathLike] = ()) -> str:
    """sha256 of a file's bytes, or of a folder's files (relative names and bytes, in sorted order)
    leaving out the sub-folders in `exclude`."""
    path = pathlib.Path(path)
    h = hashlib.sha256()
    if path.is_file():
        _hash_file(path, h)
    elif path.is_dir():
        for f in _files(path, frozenset(pathlib.Path(e) for e in exclude)):
            h.update(f.relative_to(path).as_posix().encode() + b"\0")
            _hash_file(f, h)
            h.update(b"\0")
    else:
        raise FileNotFoundError(f"cannot hash {path}: no such file or folder")
    return h.hexdigest()


def code_version(paths: Iterable[str | os.PathLike], root: str | os.PathLike,
                 exclude: Iterable[str | os.PathLike] = ()) -> str:
    """One hash over the source files of a stage's packages (what Prefect's TASK_SOURCE misses).

    `exclude`: folders inside those packages that hold data rather than code (a package's scene
    specs, say); an item that reads such a file names it among its inputs instead, so that editing
    it recomputes that item alone."""
    root = pathlib.Path(root)
    skip = [pathlib.Path(root, e) for e in exclude]
    h = hashlib.sha256()
    for p in sorted(pathlib.Path(root, p) for p in paths):
        if not p.exists():
            raise FileNotFoundError(f"code path {p} of the stage does not exist")
        h.update(p.relative_to(root).as_posix().encode() + b"\0" + content_hash(p, skip).encode())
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
