"""Stage `perceive`: per video depth, prompted detections, instance tracks and DIS flow.

Maps the cached per-video task over the corpus's videos; each task reads data/corpus/<video>/ and
writes data/perceive/<video>/ (percept.zarr, tracks.parquet, detections.parquet, metrics.json) and
reports/perceive/<video>.png. Once every video is done, reports/metrics/perceive.json is rewritten.
A failing video (corrupt, empty, a prompt that finds nothing) is reported at the end after the others.
"""
from __future__ import annotations

import functools
import pathlib
from typing import Sequence

from . import prefect_env  # noqa: F401  (before prefect)
from prefect import flow, get_run_logger

from psag.config import load_config
from psag.contracts import write_json

from .cached import Item, StageFailed, StageOutcome, map_items
from .stage_io import stage_code_files, data_dir, metrics_path, select_items, workspace

STAGE = "perceive"
SUMMARY_KEYS = ("depth_abs_rel", "depth_delta1", "temporal_consistency", "flow_epe_px", "mask_iou", "seconds")


def _perceive(cfg, corpus_dir: pathlib.Path, reports: pathlib.Path, video_id: str, out_dir: pathlib.Path):
    from psag.perception import run_video
    return run_video(cfg, video_id, corpus_dir, out_dir, reports)


@flow(name="perceive", persist_result=False)
def stage_flow(profile: str | None = None, videos: Sequence[str] | None = None,
               params_path: str = "params.yaml", root: str | None = None) -> StageOutcome:
    import psag.corpus as corpus
    from psag.perception import PerceiveConfig
    from psag.perception.items import corpus_inputs, perceive_params, summarize

    logger = get_run_logger()
    base = workspace(root)
    cfg = load_config(STAGE, PerceiveConfig, params_path, profile)
    every = list(corpus.list_videos(load_config("corpus", corpus.CorpusConfig, params_path, profile)))
    chosen = select_items(STAGE, every, videos)
    corpus_dir, out_dir = data_dir(base, "corpus"), data_dir(base, STAGE)
    items = [Item(id=v, params=perceive_params(cfg, v), out_dir=out_dir / v,
                  inputs=tuple(corpus_inputs(corpus_dir, v))) for v in chosen]
    fn = functools.partial(_perceive, cfg, corpus_dir, base / "reports" / STAGE)
    outcome = map_items(STAGE, items, fn, stage_code_files(STAGE), root=base)
    if chosen == every and outcome.results:
        write_json(metrics_path(base, STAGE), summarize(outcome.results, SUMMARY_KEYS))
        logger.info(f"wrote the metrics of {len(outcome.results)} videos")
    if outcome.failed:
        raise StageFailed(STAGE, outcome.failed)
    return outcome
