"""The one flow that runs any stage of the port (psag.stage.Stage) over its items.

    check(stage, ...)        fail fast, before any Prefect server starts: params load, items list,
                             the stage's own input check (e.g. graph: the shape library exists)
    stage_flow(stage)(...)   the Prefect flow: the cached task per item (flows/cached.py), then
                             reports/metrics/<stage>.json from the stage's summary once every item
                             of the stage was selected (a subset run leaves the metrics alone), and
                             reports/bench/timings/<stage>.json: every item's run facts (seconds)
                             from its cached record, so DVC's metrics hold results only and
                             `dvc metrics diff` shows what changed, not how long it took

The code key of an item is the content of the stage's import closure (psag/closure.py) and of this
module's: the same files dvc.yaml lists as the stage's code deps (scripts/dvc_deps.py). This module
does not import the registry (psag/stages.py): the callers look stages up, so adding a stage
leaves the keys of the others alone.
"""
from __future__ import annotations

import pathlib
from typing import Sequence

from . import prefect_env  # noqa: F401  (before prefect)
from prefect import flow, get_run_logger

from psag.closure import import_closure
from psag.contracts import write_json
from psag.stage import Item, Stage, StageError, Workspace, select

from .cached import StageFailed, StageOutcome, map_items
from .hashing import code_version


def code_files(stage: Stage, root: pathlib.Path = prefect_env.ROOT) -> list[str]:
    """The files of a stage's code key and DVC code deps: its closure and the flow's own."""
    return sorted(set(import_closure(stage.entry, root)) | set(import_closure(__name__, root)))


def workspace(params_path: str | pathlib.Path, profile: str | None, root: str | pathlib.Path | None) -> Workspace:
    return Workspace(pathlib.Path(root).resolve() if root else prefect_env.ROOT, pathlib.Path(params_path), profile)


def plan(stage: Stage, ws: Workspace, videos: Sequence[str] | None = None) -> tuple[object, list[Item], list[Item]]:
    """(config, every item, the selected items); bad params or an unknown video raise here."""
    cfg = ws.config(stage.name, stage.config)
    every = stage.items(cfg, ws)
    if not every:
        raise StageError(f"{stage.name}: no items to run (is corpus.videos empty in {ws.params_path}?)")
    return cfg, every, select(every, videos, stage.name)


def check(stage: Stage, profile: str | None = None, videos: Sequence[str] | None = None,
          params_path: str | pathlib.Path = "params.yaml", root: str | None = None) -> None:
    """Fail fast, before any Prefect server starts (ConfigError / StageError name the problem)."""
    ws = workspace(params_path, profile, root)
    cfg, _every, _chosen = plan(stage, ws, videos)
    if stage.check is not None:
        stage.check(cfg, ws)


def stage_flow(stage: Stage, dask: str | None = None):
    """The Prefect flow of `stage` (named after it); it returns the StageOutcome or raises StageFailed.

    dask: a Dask scheduler address (flows/engine.py) whose workers run the items through Prefect's
    DaskTaskRunner; None runs them in this process, one after another."""

    @flow(name=stage.name, persist_result=False)
    def run_stage(profile: str | None = None, videos: Sequence[str] | None = None,
                  params_path: str = "params.yaml", root: str | None = None) -> StageOutcome:
        logger = get_run_logger()
        ws = workspace(params_path, profile, root)
        cfg, every, chosen = plan(stage, ws, videos)
        if stage.check is not None:
            stage.check(cfg, ws)
        code = code_version(code_files(stage), prefect_env.ROOT, stage.data_exclude)
        outcome = map_items(stage.name, chosen, lambda item, out: stage.run_item(cfg, item, item.inputs, out),
                            code, root=ws.root, parallel=dask is not None)
        if stage.summarize is not None and len(chosen) == len(every) and outcome.results:
            write_json(ws.metrics(stage.name), stage.summarize(cfg, ws, outcome.results))
            write_json(ws.timings(stage.name), {n: dict(r.facts) for n, r in sorted(outcome.results.items())})
            logger.info(f"wrote {ws.metrics(stage.name)} over {len(outcome.results)} items")
        elif len(chosen) != len(every):
            logger.info("a subset of the items ran: the stage's metrics are left as they were")
        if outcome.failed:
            raise StageFailed(stage.name, outcome.failed, outcome.summary())
        return outcome

    if dask is None:
        return run_stage
    from .engine import task_runner
    return run_stage.with_options(task_runner=task_runner(dask))
