"""Stage `depth`: Consistent Video Depth Estimation per video over the perceive stage's output.

Each task reads data/perceive/<video>/percept.zarr (and the corpus ground truth for scoring) and
writes data/depth/<video>/ (depth.zarr, metrics.json) and reports/depth/<video>.png. Once every
video is done, reports/metrics/depth.json is rewritten (before/after per video and their means).
"""
from __future__ import annotations

import functools
import pathlib
from typing import Sequence

from . import prefect_env  # noqa: F401  (before prefect)
from prefect import flow, get_run_logger

from psag.config import load_config, to_plain
from psag.contracts import write_json

from .cached import Item, StageFailed, StageOutcome, map_items
from .stage_io import stage_code_files, data_dir, metrics_path, select_items, workspace

STAGE = "depth"
SUMMARY_KEYS = tuple(f"{w}.{k}" for w in ("before", "after")
                     for k in ("abs_rel", "delta1", "abs_rel_scale_aligned", "temporal_consistency")) + \
    ("improvement.abs_rel", "improvement.temporal_consistency", "poses.translation_m", "poses.rotation_deg", "seconds")


def _depth(cfg, percept_dir: pathlib.Path, corpus_dir: pathlib.Path, reports: pathlib.Path, video_id: str,
           out_dir: pathlib.Path):
    from psag.depth.stage import run_video
    return run_video(cfg, video_id, percept_dir, corpus_dir, out_dir, reports)


@flow(name="depth", persist_result=False)
def stage_flow(profile: str | None = None, videos: Sequence[str] | None = None,
               params_path: str = "params.yaml", root: str | None = None) -> StageOutcome:
    import psag.corpus as corpus
    from psag.depth import DepthConfig
    from psag.perception.items import corpus_inputs, summarize

    logger = get_run_logger()
    base = workspace(root)
    cfg = load_config(STAGE, DepthConfig, params_path, profile)
    every = list(corpus.list_videos(load_config("corpus", corpus.CorpusConfig, params_path, profile)))
    chosen = select_items(STAGE, every, videos)
    corpus_dir, percept_dir, out_dir = data_dir(base, "corpus"), data_dir(base, "perceive"), data_dir(base, STAGE)
    items = [Item(id=v, params=to_plain(cfg), out_dir=out_dir / v,
                  inputs=(percept_dir / v / "percept.zarr",
                          *[p for p in corpus_inputs(corpus_dir, v) if p.name in ("gt.zarr", "nodes.parquet")]))
             for v in chosen]
    fn = functools.partial(_depth, cfg, percept_dir, corpus_dir, base / "reports" / STAGE)
    outcome = map_items(STAGE, items, fn, stage_code_files(STAGE), root=base)
    if chosen == every and outcome.results:
        write_json(metrics_path(base, STAGE), summarize(outcome.results, SUMMARY_KEYS))
        logger.info(f"wrote the metrics of {len(outcome.results)} videos")
    if outcome.failed:
        raise StageFailed(STAGE, outcome.failed)
    return outcome
