"""The perceive and depth stages' items: their params slice and input files (the per-video cache
key), and the metrics summary over the corpus."""
from __future__ import annotations

import json
import math
import pathlib

from psag.config import to_plain
from psag.corpus.reader import GT_STORE

CORPUS_FILES = ("video.mp4", "calibration.yaml", "prompt.txt", "meta.json")   # what a user's video has too
GROUND_TRUTH_FILES = (GT_STORE, "nodes.parquet")


def perceive_params(cfg, video_id: str) -> dict:
    """The perceive config this video depends on (other videos' prompt overrides and the sections of
    the backends not chosen left out)."""
    from psag.perception.backends import BACKENDS
    plain = to_plain(cfg)
    plain["prompts"] = {video_id: cfg.prompts[video_id]} if video_id in cfg.prompts else {}
    for name in BACKENDS:
        if name != cfg.backend:
            plain.pop(name, None)
    return plain


def corpus_inputs(corpus_dir: pathlib.Path, video_id: str, ground_truth: bool = True) -> dict[str, pathlib.Path]:
    """Files of the corpus video that a stage reads, by name (ground truth, where the corpus has it:
    for the oracle backend and for evaluation)."""
    d = pathlib.Path(corpus_dir) / video_id
    names = CORPUS_FILES + (GROUND_TRUTH_FILES if ground_truth else ())
    return {n.split(".")[0]: d / n for n in names if n in CORPUS_FILES or (d / n).exists()}


def summarize(results, keys) -> dict:
    """Per video its metrics.json, and the mean of each numeric key over the videos (the run's
    seconds are the flow's timings). `results`: video -> psag.stage.ItemResult."""
    out = {}
    for video, r in sorted(results.items()):
        out[video] = _scalars(json.loads(pathlib.Path(r.artifacts["metrics"]).read_text()))
    mean = {}
    for key in keys:
        vals = [_get(m, key) for m in out.values()]
        vals = [v for v in vals if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)]
        if vals:
            mean[key] = sum(vals) / len(vals)
    out["mean"] = mean
    return out


def _scalars(d):
    """Nested mappings of numbers and strings only (lists, e.g. loss histories, stay per video)."""
    return {k: _scalars(v) if isinstance(v, dict) else v for k, v in d.items() if not isinstance(v, list)}


def _get(d: dict, dotted: str):
    for part in dotted.split("."):
        if not isinstance(d, dict) or part not in d:
            return None
        d = d[part]
    return d


def summarize_by_backend(ws, stage: str, results, keys) -> dict:
    """reports/metrics/<stage>.json: {backend: summarize() of the videos it perceived}. The sections
    of backends not run now are kept from the file, so the oracle's figures stay beside another's."""
    from psag.perception.backends import BACKENDS
    path = ws.metrics(stage)
    old = json.loads(path.read_text()) if path.exists() else {}
    out = {k: v for k, v in old.items() if k in BACKENDS}
    groups: dict[str, dict] = {}
    for video, r in results.items():
        backend = json.loads(pathlib.Path(r.artifacts["metrics"]).read_text()).get("backend", "unknown")
        groups.setdefault(backend, {})[video] = r
    out.update({b: summarize(rs, keys) for b, rs in groups.items()})
    return dict(sorted(out.items()))
