"""Stage `corpus`: render every demonstration video of the corpus with its ground truth.

Maps the cached per-video task over psag.corpus.list_videos(cfg); each task writes
data/corpus/<video>/ (video.mp4, gt.zarr, meta.json, ...). Once all videos of the corpus are
done, the manifest (data/corpus/manifest.parquet) and the metrics (reports/metrics/corpus.json)
are rewritten. A failing video is reported at the end and fails the flow (non-zero exit), after
every other video was done.
"""
from __future__ import annotations

import functools
import pathlib
import time
from typing import Sequence

from . import prefect_env  # noqa: F401  (before prefect)
from prefect import flow, get_run_logger

from psag.config import load_config
from psag.contracts import write_json

from .cached import Item, ItemResult, StageFailed, StageOutcome, map_items
from .stage_io import stage_code_files, data_dir, metrics_path, select_items, workspace

STAGE = "corpus"
# the code key is the import closure (no scene spec: each video's own spec is among its inputs,
# so editing one scene re-renders that video alone)


def _render(cfg, video_id: str, out_dir: pathlib.Path) -> ItemResult:
    import psag.corpus as corpus
    t0 = time.perf_counter()
    paths = corpus.run_video(cfg, video_id, out_dir)
    # the time goes into the cached record, not meta.json: a re-render then writes the same bytes
    return ItemResult(paths, {"render_seconds": round(time.perf_counter() - t0, 2)})


def check(profile: str | None = None, videos: Sequence[str] | None = None,
          params_path: str = "params.yaml") -> None:
    """Fail fast, before any Prefect server starts: the parameters load and the videos exist."""
    import psag.corpus as corpus
    cfg = load_config(STAGE, corpus.CorpusConfig, params_path, profile)
    select_items(STAGE, list(corpus.list_videos(cfg)), videos)


@flow(name="corpus", persist_result=False)
def stage_flow(profile: str | None = None, videos: Sequence[str] | None = None,
               params_path: str = "params.yaml", root: str | None = None) -> StageOutcome:
    import psag.corpus as corpus

    logger = get_run_logger()
    base = workspace(root)
    out_dir = data_dir(base, STAGE)
    cfg = load_config(STAGE, corpus.CorpusConfig, params_path, profile)
    every = list(corpus.list_videos(cfg))
    chosen = select_items(STAGE, every, videos)
    extra_inputs = getattr(corpus, "video_inputs", None)  # optional: files a video reads (user scenes)
    items = [Item(id=v, params=corpus.video_params(cfg, v), out_dir=out_dir / v,
                  inputs=tuple(pathlib.Path(p) for p in (extra_inputs(cfg, v) if extra_inputs else ())))
             for v in chosen]
    outcome = map_items(STAGE, items, functools.partial(_render, cfg), stage_code_files(STAGE), root=base)
    if chosen == every and outcome.results:
        summary = corpus.summarize(cfg, outcome.results)
        for video, facts in outcome.facts.items():  # a cached video: the seconds of its render
            if isinstance(summary.get(video), dict) and "render_seconds" in facts:
                summary[video]["render_seconds"] = facts["render_seconds"]
        write_json(metrics_path(base, STAGE), summary)
        corpus.write_manifest(outcome.results, out_dir / "manifest.parquet")
        logger.info(f"wrote the manifest and metrics of {len(outcome.results)} videos")
    elif chosen != every:
        logger.info("a subset of the videos ran: manifest and metrics are left as they were")
    if outcome.failed:
        raise StageFailed(STAGE, outcome.failed)
    return outcome
