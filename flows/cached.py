"""The per-item cached task that the generic stage flow maps over a stage's items.

Cache key = content hashes of the item's inputs + its params slice + a hash of the stage's code
(its import closure) + its output folder (flows/hashing.py). The key is computed once in the flow
and handed to the task, whose cache policy returns it. The task runs the item into a staging folder
beside its output folder and swaps it in whole only when the item succeeded, so a failing item
leaves its last good output intact. The cached result is small: the artifact paths (relative to the
workspace root) and their content hashes, plus facts of the run that are not data (how long it
took): kept in the record, they leave the artifacts byte-reproducible. Before reusing a cached
result, the flow checks those artifacts: one that is missing or altered makes the task run again
(refresh_cache). A failing item is recorded and the flow goes on with the others.
"""
from __future__ import annotations

import dataclasses
import pathlib
import time
from typing import Any, Callable, Mapping, Sequence

from . import prefect_env  # noqa: F401  (before prefect)
from prefect import get_run_logger, task
from prefect.cache_policies import CachePolicy
from prefect.serializers import JSONSerializer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from psag.contracts import atomic_path, remove_stale_temps
from psag.stage import Item, ItemResult, check_id

from .hashing import content_hash, item_key
from .records import RecordRefused, read_record


@dataclasses.dataclass
class StageOutcome:
    stage: str
    results: dict[str, ItemResult] = dataclasses.field(default_factory=dict)  # name -> artifacts (abs) + facts
    cached: list[str] = dataclasses.field(default_factory=list)
    recomputed: dict[str, str] = dataclasses.field(default_factory=dict)  # name -> why a cache hit was refused
    failed: dict[str, str] = dataclasses.field(default_factory=dict)      # name -> error message
    order: list[str] = dataclasses.field(default_factory=list)            # every item's name, in run order

    def status(self, name: str) -> str:
        if name in self.failed:
            return f"failed: {self.failed[name]}"
        if name in self.cached:
            return "cached"
        return f"computed ({self.recomputed[name]})" if name in self.recomputed else "computed"

    def summary(self) -> str:
        ran = len(self.results) - len(self.cached)
        text = f"{self.stage}: {len(self.results)} done ({len(self.cached)} cached, {ran} computed)"
        if self.failed:
            text += f", {len(self.failed)} failed"
        return "\n".join([text] + [f"  {self.stage}:{n}: {self.status(n)}" for n in self.order])


class StageFailed(RuntimeError):
    """Some items of a stage failed; raised after all the others were done."""

    def __init__(self, stage: str, failed: Mapping[str, str], summary: str = ""):
        self.stage, self.failed = stage, dict(failed)
        lines = summary or "\n".join(f"  {k}: {v}" for k, v in self.failed.items())
        super().__init__(f"stage {stage}: {len(self.failed)} item(s) failed\n{lines}")


@dataclasses.dataclass
class _KeyFromFlow(CachePolicy):
    """The key is computed by the flow from content hashes and passed in as `cache_key`."""

    def compute_key(self, task_ctx, inputs, flow_parameters, **kwargs):
        return inputs["cache_key"]


def _relative(path: pathlib.Path, root: pathlib.Path) -> str:
    path = path.resolve()
    return path.relative_to(root).as_posix() if path.is_relative_to(root) else str(path)


def _check_record(record: Any, root: pathlib.Path) -> str | None:
    """None if every artifact of a cached record is present and unchanged, else what is wrong."""
    try:
        artifacts, digests = record["artifacts"], record["digests"]
    except (TypeError, KeyError):
        return "cached record is malformed"
    for name, rel in artifacts.items():
        path = root / rel
        if not path.exists():
            return f"artifact {name} ({rel}) is missing"
        if content_hash(path) != digests.get(name):
            return f"artifact {name} ({rel}) was altered"
    return None


def _staged(path: pathlib.Path, staging: pathlib.Path, out_dir: pathlib.Path) -> pathlib.Path:
    """Where an artifact written into the staging folder lies once that folder is swapped in."""
    path = pathlib.Path(path)
    return out_dir / path.relative_to(staging) if path.is_relative_to(staging) else path


def make_item_task(stage: str, run: Callable[[Item, pathlib.Path], ItemResult], items: Mapping[str, Item],
                   root: pathlib.Path, storage: pathlib.Path):
    """A Prefect task running run(item, staging folder) -> ItemResult for items[item_name], cached by
    `cache_key`; the staging folder replaces the item's out_dir only once run returned."""
    root = root.resolve()

    def run_item(item_name: str, cache_key: str) -> dict:
        item = items[item_name]
        out_dir = item.out_dir.resolve()
        t0 = time.perf_counter()
        with atomic_path(out_dir, directory=True) as staging:
            result = run(item, staging)
            if not isinstance(result, ItemResult) or not result.artifacts:
                raise TypeError(f"{stage} item {item_name!r}: the stage returned {result!r}, "
                                "expected an ItemResult with a non-empty {artifact name: path} mapping")
            for name, path in result.artifacts.items():
                if not pathlib.Path(path).exists():
                    raise FileNotFoundError(f"{stage} item {item_name!r}: artifact {name} not written at {path}")
        facts = {"seconds": round(time.perf_counter() - t0, 2), **result.facts}
        record = {"item": item_name, "artifacts": {}, "digests": {}, "facts": facts}
        for name, path in result.artifacts.items():
            path = _staged(path, staging, out_dir)
            record["artifacts"][name] = _relative(path, root)
            record["digests"][name] = content_hash(path)
        return record

    return task(
        run_item, name=stage, task_run_name=f"{stage}:{{item_name}}",
        cache_policy=_KeyFromFlow(), persist_result=True, cache_result_in_memory=False, result_serializer=JSONSerializer(),
        result_storage=storage.resolve(), retries=0,  # a Path: local storage, no server-side block
    )


def _progress() -> Progress:
    return Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[item]}"), TimeElapsedColumn())


def _input_hashes(item: Item, root: pathlib.Path) -> dict[str, str]:
    missing = [f"{name} ({path})" for name, path in item.inputs.items() if not pathlib.Path(path).exists()]
    if missing:
        raise FileNotFoundError(f"missing input {', '.join(missing)}")
    return {f"{name}:{_relative(pathlib.Path(p), root)}": content_hash(p) for name, p in item.inputs.items()}


def map_items(stage: str, items: Sequence[Item], run: Callable[[Item, pathlib.Path], ItemResult], code: str,
              root: str | pathlib.Path = prefect_env.ROOT, storage: str | pathlib.Path | None = None,
              show_progress: bool = True, parallel: bool = False) -> StageOutcome:
    """Run the cached task over `items` (inside a flow); failures are collected, not raised.

    `root` is the workspace the artifacts live in (records hold paths relative to it), `storage`
    the result storage (default: root/.prefect/results), `code` the hash of the stage's code.
    `parallel`: submit every item to the flow's task runner (Dask workers, flows/engine.py) and
    collect them as they finish; else run them here, in order. Keys, record checks and the outcome
    (in item order) are the same either way: they are made here, before any task runs.
    """
    root = pathlib.Path(root).resolve()
    storage = pathlib.Path(storage).resolve() if storage else root / ".prefect" / "results"
    logger = get_run_logger()
    outcome = StageOutcome(stage)
    by_name: dict[str, Item] = {}
    for item in items:
        check_id(item.id, f"{stage}: item id")
        if item.name in by_name:
            raise ValueError(f"{stage}: item {item.name!r} is listed twice")
        by_name[item.name] = item
    runner = make_item_task(stage, run, by_name, root, storage)

    def settle(name: str, state) -> None:
        if state.is_completed():
            record = state.result()
            outcome.results[name] = ItemResult({n: root / p for n, p in record["artifacts"].items()},
                                               dict(record.get("facts") or {}))
            if state.name == "Cached":
                outcome.cached.append(name)
        else:
            exc = state.result(raise_on_failure=False)
            outcome.failed[name] = f"{type(exc).__name__}: {exc}" if isinstance(exc, BaseException) else str(exc)
            logger.error(f"{stage}:{name} failed: {outcome.failed[name]}")

    pending = {}
    with _progress() if show_progress else _NoProgress() as bar:
        bar_task = bar.add_task(stage, total=len(items), item="")
        for item in items:
            name = item.name
            outcome.order.append(name)
            bar.update(bar_task, item=f"{stage}:{name}")
            try:
                remove_stale_temps(item.out_dir)  # staging folders of a killed run, before anything is hashed
                key = item_key(stage, name, item.params, _input_hashes(item, root), code,
                               _relative(item.out_dir, root))
            except (FileNotFoundError, ValueError) as exc:
                outcome.failed[name] = str(exc)
                logger.error(f"{stage}:{name}: {exc}")
                bar.advance(bar_task)
                continue
            # reuse only a record on disk whose artifacts check out; anything else runs afresh
            # (refresh also keeps Prefect from answering with a record it holds in memory)
            refresh = True
            if (storage / key).is_file():  # read as plain JSON first: Prefect runs any serializer it names
                try:
                    problem = _check_record(read_record(storage / key), root)
                except RecordRefused as exc:  # a damaged, foreign or planted file
                    problem = str(exc)
                refresh = problem is not None
                if problem:
                    outcome.recomputed[name] = problem
                    logger.warning(f"{stage}:{name}: {problem}; recomputing")
            call = runner.with_options(refresh_cache=True) if refresh else runner
            if parallel:
                pending[name] = call.submit(name, key)
            else:
                settle(name, call(name, key, return_state=True))
                bar.advance(bar_task)
        if pending:
            from prefect.futures import as_completed
            names = {id(f): n for n, f in pending.items()}
            for future in as_completed(list(pending.values())):
                bar.update(bar_task, item=f"{stage}:{names[id(future)]} done")
                bar.advance(bar_task)
            for name in (n for n in outcome.order if n in pending):
                pending[name].wait()
                settle(name, pending[name].state)
    logger.info(outcome.summary())
    return outcome


class _NoProgress:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def add_task(self, *a, **k):
        return 0

    def update(self, *a, **k):
        pass

    def advance(self, *a, **k):
        pass
