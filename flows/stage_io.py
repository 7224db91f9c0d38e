"""Where stages put things, shared by every stage flow."""
from __future__ import annotations

import pathlib
from typing import Sequence

from .prefect_env import ROOT



def workspace(root: str | pathlib.Path | None) -> pathlib.Path:
    """The folder holding data/, reports/ and .prefect/results: the repository unless a test says otherwise."""
    return pathlib.Path(root).resolve() if root else ROOT


def data_dir(root: pathlib.Path, stage: str) -> pathlib.Path:
    return root / "data" / stage


def metrics_path(root: pathlib.Path, stage: str) -> pathlib.Path:
    return root / "reports" / "metrics" / f"{stage}.json"


def select_items(stage: str, known: Sequence[str], wanted: Sequence[str] | None) -> list[str]:
    """The items to run: all of `known`, or the `wanted` ones (an unknown name is an error naming it)."""
    if not wanted:
        return list(known)
    unknown = [w for w in wanted if w not in known]
    if unknown:
        raise ValueError(f"{stage}: unknown video {unknown[0]!r} (known: {', '.join(known) or 'none'})")
    return [k for k in known if k in set(wanted)]


def stage_code_files(stage: str, root: pathlib.Path = ROOT) -> list[str]:
    """The repository files whose content is the stage's code key (and its DVC code deps): the import
    closure of the flow module that runs it, which imports the stage's package."""
    from psag.closure import import_closure
    return import_closure(f"flows.{stage}", root)
