"""Stage `graph`: the Parquet PSAG of every demonstration video (data/graph/<video>/).

Makes sure the shape library and encoder exist (helper stage `shapes`, cached), then maps the
cached per-video task over the corpus's videos; inputs are the video's corpus folder (and, with
the depth source, its depth and perceive folders) and the shape library. graph.source (depth by
default) writes data/graph/<video>/, the PSAG the later stages read; graph.compare_source (gt by
default) is built the same way into data/graph_<source>/<video>/, so that the cost of perception
shows beside it. Once every video is done, reports/metrics/graph.json is rewritten with one entry
per source built. A failing video is reported at the end and fails the flow, after the others.
"""
from __future__ import annotations

import functools
import json
import pathlib
from typing import Sequence

from . import prefect_env  # noqa: F401  (before prefect)
from prefect import flow, get_run_logger

from psag.config import load_config
from psag.contracts import write_json

from .cached import Item, StageFailed, StageOutcome, map_items
from .shapes import ensure_shapes
from .stage_io import stage_code_files, data_dir, metrics_path, select_items, workspace

STAGE = "graph"


def _build(cfg, base: pathlib.Path, video: str, out_dir: pathlib.Path) -> dict[str, str]:
    from psag.graph.stage import run_video
    return run_video(cfg, video, base, out_dir)


@flow(name="graph", persist_result=False)
def stage_flow(profile: str | None = None, videos: Sequence[str] | None = None,
               params_path: str = "params.yaml", root: str | None = None) -> StageOutcome:
    from psag.corpus.config import CorpusConfig
    from psag.graph import stage
    from psag.graph.config import GraphConfig

    logger = get_run_logger()
    base = workspace(root)
    cfg = load_config(STAGE, GraphConfig, params_path, profile)
    corpus_cfg = load_config("corpus", CorpusConfig, params_path, profile)
    shapes = ensure_shapes(cfg, corpus_cfg, base)
    every = stage.list_videos(corpus_cfg)
    chosen = select_items(STAGE, every, videos)
    results, failed = {}, {}
    for c in cfg.builds():
        # data/graph/<video> for the stage's source, the design's path; data/graph_<source>/ beside it
        out_dir = data_dir(base, STAGE) if c is cfg else data_dir(base, f"{STAGE}_{c.source}")
        items = [Item(id=v, params=stage.video_params(c, v), out_dir=out_dir / v,
                      inputs=tuple(stage.input_dirs(c, base, v)) + (pathlib.Path(shapes["encoder"]),))
                 for v in chosen]
        outcome = map_items(STAGE, items, functools.partial(_build, c, base), stage_code_files(STAGE), root=base)
        results[c.source] = (c, outcome)
        failed.update({f"{v} ({c.source})": why for v, why in outcome.failed.items()})
    if chosen == every and all(o.results for _, o in results.values()):
        path = metrics_path(base, STAGE)
        summary = json.loads(path.read_text()) if path.exists() else {}
        for c, o in results.values():
            summary = stage.summarize(c, o.results, summary)
        write_json(path, summary)
        logger.info(f"wrote the graph metrics of {len(every)} videos ({', '.join(results)} perception)")
    elif chosen != every:
        logger.info("a subset of the videos ran: metrics are left as they were")
    outcome = results[cfg.source][1]
    if failed:
        raise StageFailed(STAGE, failed)
    return outcome
