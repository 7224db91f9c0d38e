"""The per-video cached task that every stage flow maps over its videos.

Cache key = content hashes of the item's input files + its params slice + a hash of the stage's
code + its output folder (flows/hashing.py). The key is computed once in the flow and handed to
the task, whose cache policy returns it. The cached result is small: the artifact paths (relative
to the repository root) and their content hashes, plus small facts of the run that are not data
(how long it took): kept in the record, they leave the artifacts byte-reproducible. Before reusing
a cached result, the flow checks those artifacts: one that is missing or altered makes the task run
again (refresh_cache).
A failing item is recorded and the flow goes on with the others; the caller raises at the end.
"""
from __future__ import annotations

import dataclasses
import pathlib
import re
from typing import Any, Callable, Iterable, Mapping, Sequence

from . import prefect_env  # noqa: F401  (before prefect)
from prefect import get_run_logger, task
from prefect.cache_policies import CachePolicy
from prefect.serializers import JSONSerializer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from .hashing import code_version, content_hash, item_key
from .records import RecordRefused, read_record

_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


@dataclasses.dataclass(frozen=True)
class Item:
    """One unit of a stage's work (a video or a test scene)."""
    id: str
    params: Any                       # the JSON-able slice of the stage's params this item uses
    out_dir: pathlib.Path             # where its artifacts go
    inputs: tuple[pathlib.Path, ...] = ()  # files or folders whose contents it reads


@dataclasses.dataclass(frozen=True)
class ItemResult:
    """What an item function may return instead of a bare {artifact name: path} mapping: the
    artifacts and facts of the run (JSON-able, e.g. seconds taken) for the record, not the data."""
    artifacts: Mapping[str, str]
    facts: Mapping[str, Any] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class StageOutcome:
    stage: str
    results: dict[str, dict[str, str]] = dataclasses.field(default_factory=dict)  # id -> name -> abs path
    facts: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)    # id -> facts of its run
    cached: list[str] = dataclasses.field(default_factory=list)
    recomputed: dict[str, str] = dataclasses.field(default_factory=dict)  # id -> why a cache hit was refused
    failed: dict[str, str] = dataclasses.field(default_factory=dict)      # id -> error message

    def summary(self) -> str:
        ran = len(self.results) - len(self.cached)
        text = f"{self.stage}: {len(self.results)} done ({len(self.cached)} cached, {ran} computed)"
        if self.failed:
            text += f", {len(self.failed)} failed: " + "; ".join(f"{k}: {v}" for k, v in self.failed.items())
        return text


class StageFailed(RuntimeError):
    """Some items of a stage failed; raised after all the others were done."""

    def __init__(self, stage: str, failed: Mapping[str, str]):
        self.stage, self.failed = stage, dict(failed)
        lines = "\n".join(f"  {k}: {v}" for k, v in self.failed.items())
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


def make_item_task(stage: str, fn: Callable[[str, pathlib.Path], Mapping[str, str] | ItemResult],
                   root: pathlib.Path, storage: pathlib.Path):
    """A Prefect task running fn(item_id, out_dir) -> {artifact name: path} (or an ItemResult),
    cached by `cache_key`."""
    root = root.resolve()

    def run_item(item_id: str, out_dir: str, cache_key: str) -> dict:
        out = pathlib.Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        artifacts, facts = fn(item_id, out), {}
        if isinstance(artifacts, ItemResult):
            artifacts, facts = artifacts.artifacts, dict(artifacts.facts)
        if not isinstance(artifacts, Mapping) or not artifacts:
            raise TypeError(f"{stage} item {item_id!r}: the stage returned {artifacts!r}, "
                            "expected a non-empty {artifact name: path} mapping")
        record = {"item": item_id, "artifacts": {}, "digests": {}, "facts": facts}
        for name, path in artifacts.items():
            path = pathlib.Path(path)
            if not path.exists():
                raise FileNotFoundError(f"{stage} item {item_id!r}: artifact {name} not written at {path}")
            record["artifacts"][name] = _relative(path, root)
            record["digests"][name] = content_hash(path)
        return record

    return task(
        run_item, name=stage, task_run_name=f"{stage}:{{item_id}}",
        cache_policy=_KeyFromFlow(), persist_result=True, cache_result_in_memory=False, result_serializer=JSONSerializer(),
        result_storage=storage.resolve(), retries=0,  # a Path: local storage, no server-side block
    )


def _progress() -> Progress:
    return Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[item]}"), TimeElapsedColumn())


def map_items(stage: str, items: Sequence[Item], fn: Callable[[str, pathlib.Path], Mapping[str, str]],
              code_paths: Iterable[str], root: str | pathlib.Path = prefect_env.ROOT,
              storage: str | pathlib.Path | None = None, show_progress: bool = True,
              code_root: str | pathlib.Path = prefect_env.ROOT, code_exclude: Iterable[str] = ()) -> StageOutcome:
    """Run the cached task over `items` in order (inside a flow); failures are collected, not raised.

    `root` is the workspace the artifacts live in (records hold paths relative to it), `storage`
    the result storage (default: root/.prefect/results), `code_paths` are relative to `code_root`,
    and `code_exclude` names data folders inside them that the items' inputs cover instead.
    """
    root = pathlib.Path(root).resolve()
    storage = pathlib.Path(storage).resolve() if storage else root / ".prefect" / "results"
    logger = get_run_logger()
    outcome = StageOutcome(stage)
    seen = set()
    for item in items:
        if not _ID.match(item.id) or item.id in seen:
            raise ValueError(f"{stage}: item id {item.id!r} is not a unique name of letters, digits, '_', '.', '-'")
        seen.add(item.id)
    version = code_version(code_paths, code_root, code_exclude)
    runner = make_item_task(stage, fn, root, storage)
    with _progress() if show_progress else _NoProgress() as bar:
        bar_task = bar.add_task(stage, total=len(items), item="")
        for item in items:
            bar.update(bar_task, item=item.id)
            try:
                inputs = {_relative(pathlib.Path(p), root): content_hash(p) for p in item.inputs}
                key = item_key(stage, item.id, item.params, inputs, version, _relative(item.out_dir, root))
            except (FileNotFoundError, ValueError) as exc:
                outcome.failed[item.id] = str(exc)
                logger.error(f"{stage}:{item.id}: {exc}")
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
                    outcome.recomputed[item.id] = problem
                    logger.warning(f"{stage}:{item.id}: {problem}; recomputing")
            call = runner.with_options(refresh_cache=True) if refresh else runner
            state = call(item.id, str(item.out_dir.resolve()), key, return_state=True)
            if state.is_completed():
                record = state.result()
                outcome.results[item.id] = {n: str(root / p) for n, p in record["artifacts"].items()}
                outcome.facts[item.id] = dict(record.get("facts") or {})
                if state.name == "Cached":
                    outcome.cached.append(item.id)
            else:
                exc = state.result(raise_on_failure=False)
                outcome.failed[item.id] = f"{type(exc).__name__}: {exc}" if isinstance(exc, BaseException) else str(exc)
                logger.error(f"{stage}:{item.id} failed: {outcome.failed[item.id]}")
            bar.advance(bar_task)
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
