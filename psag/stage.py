"""The port every stage implements; the generic flow (flows/stage_flow.py) runs any of them.

A stage lists its items (videos, test scenes, trials); each item has an id, the slice of params it
uses, the files it reads and the folder it writes. `run_item` writes that folder only (the flow hands
it a staging folder and swaps it in whole when the item succeeded) and, for pictures, the stage's
reports folder. No Prefect here: stages are plain functions, testable without a server.
"""
from __future__ import annotations

import dataclasses
import pathlib
import re
from typing import Any, Callable, Mapping, Sequence

from psag.config import load_config

_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


class StageError(ValueError):
    """A stage's inputs or items are unusable; the message names the stage and the input."""


def check_id(item_id: str, what: str = "item id") -> str:
    """The one rule for video and item ids: letters, digits, '_', '.', '-', starting with a letter or digit
    (they name folders and cache records)."""
    if not isinstance(item_id, str) or not _ID.match(item_id):
        raise ValueError(f"{what} {item_id!r}: must be letters, digits, '_', '.', '-' (starting with a letter or digit)")
    return item_id


@dataclasses.dataclass(frozen=True)
class Item:
    id: str                            # check_id
    params: Any                        # the JSON-able slice of params this item uses (part of its key)
    inputs: Mapping[str, pathlib.Path]  # name -> file or folder whose content it reads (hashed into the key)
    out_dir: pathlib.Path              # where its artifacts go (staged and swapped in whole)
    build: str = ""                    # which of several builds of one id (graph: its perception source)
    reports: pathlib.Path | None = None  # where its pictures go (outside the cache key: derived output)

    @property
    def name(self) -> str:
        """Unique within a stage run; names task runs and progress (`<stage>:<name>`)."""
        return f"{self.id}@{self.build}" if self.build else self.id


@dataclasses.dataclass(frozen=True)
class ItemResult:
    artifacts: Mapping[str, pathlib.Path]   # name -> written path (inside out_dir or the reports folder)
    facts: Mapping[str, Any] = dataclasses.field(default_factory=dict)  # JSON-able run facts, never in data


@dataclasses.dataclass(frozen=True)
class Workspace:
    root: pathlib.Path                 # holds data/, reports/, .prefect/
    params_path: pathlib.Path
    profile: str | None = None

    def data(self, stage: str) -> pathlib.Path:
        return self.root / "data" / stage

    def reports(self, stage: str) -> pathlib.Path:
        return self.root / "reports" / stage

    def metrics(self, stage: str) -> pathlib.Path:
        return self.root / "reports" / "metrics" / f"{stage}.json"

    def timings(self, stage: str) -> pathlib.Path:
        """Each item's run facts (seconds, ...): beside the benchmarks, out of DVC's metrics."""
        return self.root / "reports" / "bench" / "timings" / f"{stage}.json"

    def config(self, section: str, cls):
        return load_config(section, cls, self.params_path, self.profile)


@dataclasses.dataclass(frozen=True)
class Stage:
    name: str                          # the params.yaml section and dvc stage name
    config: type                       # frozen dataclass of the section (the stage package's config.py)
    entry: str                         # dotted module whose import closure inside the repo is the code key
    items: Callable[[Any, Workspace], list[Item]]
    run_item: Callable[[Any, Item, Mapping[str, pathlib.Path], pathlib.Path], ItemResult]
    summarize: Callable[[Any, Workspace, Mapping[str, ItemResult]], dict] | None = None
    check: Callable[[Any, Workspace], None] | None = None   # fail-fast input check, before any server
    data_exclude: tuple[str, ...] = ()  # folders inside the closure that hold data, not code


def require(paths: Mapping[str, pathlib.Path], stage: str, item: str, hint: str) -> None:
    """An item's inputs exist, else a StageError naming the item, the missing path and what to run."""
    missing = [f"{n} ({p})" for n, p in paths.items() if not pathlib.Path(p).exists()]
    if missing:
        raise StageError(f"{stage} {item}: missing {', '.join(missing)}; {hint}")


def select(items: Sequence[Item], wanted: Sequence[str] | None, stage: str) -> list[Item]:
    """The items to run: all, or those whose id is in `wanted` (an unknown id is an error naming it)."""
    if not wanted:
        return list(items)
    known = sorted({i.id for i in items})
    unknown = [w for w in wanted if w not in known]
    if unknown:
        raise StageError(f"{stage}: unknown video {unknown[0]!r} (known: {', '.join(known) or 'none'})")
    return [i for i in items if i.id in set(wanted)]
