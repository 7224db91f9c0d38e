"""The parameter version a stage's metrics came from: a git commit and a hash of its params.

commit: the last commit of reports/metrics/<stage>.json when the workspace's file is that commit's;
otherwise (changed or never committed: a run since) the code's HEAD, marked as uncommitted.
params: sha256 of the stage's params.yaml section with the profile applied (canonical JSON), so two
versions of the page show at a glance whether a stage ran with the same parameters.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import pathlib
import subprocess

from psag.config import ConfigError, section_params
from psag.stage import Workspace


@dataclasses.dataclass(frozen=True)
class StageVersion:
    params: str | None     # 12 hex digits, None when params.yaml has no such section
    commit: str | None     # short sha, None without git
    state: str             # "committed", "uncommitted" or "no git"


def _git(root: pathlib.Path, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def params_hash(ws: Workspace, stage: str) -> str | None:
    try:
        section, profile = section_params(stage, ws.params_path, ws.profile)
    except ConfigError:
        return None
    text = json.dumps({"profile": profile, stage: section}, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def stage_version(ws: Workspace, stage: str, code_root: pathlib.Path) -> StageVersion:
    metrics = ws.metrics(stage)
    if _git(ws.root, "rev-parse", "--is-inside-work-tree") == "true" and metrics.is_file():
        rel = metrics.relative_to(ws.root).as_posix()
        last = _git(ws.root, "log", "-1", "--format=%h", "--", rel)
        clean = _git(ws.root, "status", "--porcelain", "--", rel) == ""
        if last and clean:
            return StageVersion(params_hash(ws, stage), last, "committed")
    head = _git(code_root, "rev-parse", "--short", "HEAD")
    return StageVersion(params_hash(ws, stage), head, "uncommitted" if head else "no git")
