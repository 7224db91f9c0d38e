"""What the page shows, found on disk: the pictures the stages wrote under reports/<stage>/, their
metrics, Table I and the robot replays. Nothing here renders; a missing thing is listed with the
stage that would write it, so the page can say "not run yet".

Paths are relative to reports/ (where index.html lies), so the page and its pictures move together.
"""
from __future__ import annotations

import dataclasses
import json
import os
import pathlib

from psag.config import ConfigError, section_params
from psag.stage import Workspace

from .version import StageVersion, stage_version


@dataclasses.dataclass(frozen=True)
class Picture:
    caption: str
    stage: str                     # the stage that writes it
    path: str                      # relative to reports/
    present: bool


@dataclasses.dataclass(frozen=True)
class Section:
    id: str                        # a video or a test scene
    pictures: tuple[Picture, ...]
    links: tuple[tuple[str, str], ...] = ()   # (caption, path relative to reports/)


@dataclasses.dataclass(frozen=True)
class StageSummary:
    name: str
    metrics: dict | None           # reports/metrics/<stage>.json, None when the stage has not run
    version: StageVersion


@dataclasses.dataclass(frozen=True)
class Contents:
    videos: tuple[Section, ...]
    scenes: tuple[Section, ...]
    table1: str | None             # reports/evaluate/table1.md
    stages: tuple[StageSummary, ...]
    evaluation: tuple[Picture, ...] = ()   # the evaluate stage's pictures (success bars), beside Table I


def _section(ws: Workspace, name: str) -> dict:
    try:
        return section_params(name, ws.params_path, ws.profile)[0]
    except ConfigError:
        return {}


def _picture(ws: Workspace, caption: str, stage: str, name: str) -> Picture:
    rel = f"{stage}/{name}"
    return Picture(caption, stage, rel, (ws.root / "reports" / rel).is_file())


def video_pictures(ws: Workspace, video: str) -> tuple[Picture, ...]:
    graph = _section(ws, "graph")
    sources = [s for s in (graph.get("source", "depth"), graph.get("compare_source")) if s]
    builds = [("", "perceived"), ("_gt", "ground-truth perception")]
    pics = [_picture(ws, "frames", "corpus", f"{video}.png"),
            _picture(ws, "masks (tracks), perceived depth and flow", "perceive", f"{video}.png"),
            _picture(ws, "depth before / after the depth stage", "depth", f"{video}.png")]
    for src in sources:
        pics.append(_picture(ws, f"the PSAG as a graph ({src} perception)", "graph", f"{video}_{src}_graph.png"))
        pics.append(_picture(ws, f"contact timeline ({src} perception)", "graph", f"{video}_{src}_contacts.png"))
    for tag, what in builds:
        force = _picture(ws, f"grounded force against the recorded wrench ({what} PSAG)", "ground",
                         f"{video}{tag}_force.png")
        loss = _picture(ws, f"loss curves of Eq. 1 ({what} PSAG)", "ground", f"{video}{tag}_loss.png")
        if tag == "" or force.present or loss.present:   # the gt build is optional (ground.sources)
            pics += [force, loss]
    return tuple(pics)


def scene_section(ws: Workspace, scene: str) -> Section:
    pics = [_picture(ws, "fused cloud with the fitted objects", "transfer", f"{scene}_scene.png"),
            _picture(ws, "the transferred tool path over the scene", "transfer", f"{scene}_path.png")]
    # the execute stage's pictures of its trials: reports/execute/<scene>-s<seed>_<method>.png
    pics += [_picture(ws, f"robot execution {p.stem}", "execute", p.name)
             for p in sorted(ws.reports("execute").glob(f"{scene}-s*_*.png"))]
    links = []
    execute = ws.data("execute")
    if execute.is_dir():   # trials are <scene>-s<seed>/<method>/meshcat.html (the execute stage)
        for replay in sorted(execute.glob(f"{scene}-s*/*/meshcat.html")):
            trial, method = replay.parent.parent.name, replay.parent.name
            links.append((f"robot replay {trial} ({method})",
                          pathlib.Path(os.path.relpath(replay, ws.root / "reports")).as_posix()))
    return Section(scene, tuple(pics), tuple(links))


def read_metrics(path: pathlib.Path) -> dict | None:
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
    except ValueError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from None
    return data if isinstance(data, dict) else {"value": data}


def collect(ws: Workspace, stages: tuple[str, ...], code_root: pathlib.Path) -> Contents:
    videos = sorted(_section(ws, "corpus").get("videos") or {})
    scenes = list(_section(ws, "transfer").get("scenes") or [])
    table1 = ws.reports("evaluate") / "table1.md"
    summaries = tuple(StageSummary(s, read_metrics(ws.metrics(s)), stage_version(ws, s, code_root))
                      for s in stages)
    return Contents(videos=tuple(Section(v, video_pictures(ws, v)) for v in videos),
                    scenes=tuple(scene_section(ws, s) for s in scenes),
                    table1=table1.read_text() if table1.is_file() else None, stages=summaries,
                    evaluation=tuple(_picture(ws, p.stem.replace("_", " "), "evaluate", p.name)
                                     for p in sorted(ws.reports("evaluate").glob("*.png"))))
