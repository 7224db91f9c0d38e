"""Stage `report`: reports/index.html, one static page over whatever the other stages wrote.

One item (`index`). Its params are the page's catalogue, listed from disk by psag.report.contents
(which pictures exist, the test scenes' robot replays, each stage's parameter version); its inputs
are the files the page shows or is drawn from (the stages' picture folders, their metrics, Table I,
the grounded videos' losses.parquet), so the page is rendered again exactly when one of them
changes. It writes reports/index.html beside the stages' picture folders (relative links), its own
pictures in reports/report/, the `dvc plots` data in reports/plots/ and data/report/contents.json (what the page
shows). Then, when Chromium is installed (report.browser_check), it opens the page headless: a
console error or a broken image fails the item; the screenshot goes to reports/report/screenshot.jpg.
"""
from __future__ import annotations

import dataclasses
import json
import pathlib

from psag.config import to_plain
from psag.contracts import write_json, write_text
from psag.stage import Item, ItemResult, Stage, Workspace

from .config import ReportConfig
from .contents import Contents, Picture, Section, StageSummary, collect, read_metrics
from .version import StageVersion

CODE_ROOT = pathlib.Path(__file__).resolve().parents[2]
SCREENSHOT = "report/screenshot.jpg"   # relative to reports/


def _catalogue(c: Contents) -> dict:
    """The contents as the item's params (metrics left out: they are inputs, hashed by content)."""
    plain = to_plain(dataclasses.asdict(c))
    for s in plain["stages"]:
        s.pop("metrics")
    plain.pop("table1")
    return plain


def _contents(catalogue: dict, inputs) -> Contents:
    def section(d):
        return Section(d["id"], tuple(Picture(**p) for p in d["pictures"]), tuple(tuple(x) for x in d["links"]))

    table1 = inputs.get("table1")
    return Contents(
        videos=tuple(section(d) for d in catalogue["videos"]), scenes=tuple(section(d) for d in catalogue["scenes"]),
        table1=pathlib.Path(table1).read_text() if table1 else None,
        evaluation=tuple(Picture(**p) for p in catalogue["evaluation"]),
        stages=tuple(StageSummary(s["name"], read_metrics(pathlib.Path(inputs[f"{s['name']}_metrics"]))
                                  if f"{s['name']}_metrics" in inputs else None, StageVersion(**s["version"]))
                     for s in catalogue["stages"]))


def items(cfg: ReportConfig, ws: Workspace) -> list[Item]:
    contents = collect(ws, cfg.stages, CODE_ROOT)
    inputs: dict[str, pathlib.Path] = {}
    for s in cfg.stages:
        if ws.metrics(s).is_file():
            inputs[f"{s}_metrics"] = ws.metrics(s)
        if ws.reports(s).is_dir():
            inputs[f"{s}_pictures"] = ws.reports(s)
    if (ws.reports("evaluate") / "table1.md").is_file():
        inputs["table1"] = ws.reports("evaluate") / "table1.md"
    for losses in sorted(ws.data("ground").glob("*/losses.parquet")):
        inputs[f"losses_{losses.parent.name}"] = losses
    params = {"config": to_plain(cfg), "catalogue": _catalogue(contents)}
    return [Item(id="index", params=params, inputs=inputs, out_dir=ws.data("report"), reports=ws.reports("report"))]


def _own_pictures(inputs, reports: pathlib.Path) -> tuple[list[Picture], dict[str, pathlib.Path]]:
    """The report's pictures across videos and the dvc plots data, from the inputs."""
    from psag.report import figures, plots

    written: dict[str, pathlib.Path] = {}
    curves = {k.removeprefix("losses_"): plots.loss_rows(pathlib.Path(p)) for k, p in inputs.items()
              if k.startswith("losses_")}
    loss_dir = reports.parent / "plots" / "losses"
    for stale in loss_dir.glob("*.csv") if loss_dir.is_dir() else ():
        if stale.stem not in curves:
            stale.unlink()
    for video in curves:
        written[f"losses_csv_{video}"] = plots.write_losses_of(video, curves[video], loss_dir)
    depth = read_metrics(pathlib.Path(inputs["depth_metrics"])) if "depth_metrics" in inputs else None
    rows = plots.depth_rows(depth or {})
    if rows:
        written["depth_csv"] = plots.write_depth(rows, reports.parent / "plots" / "depth.csv")
        written["depth_png"] = figures.depth_bars(rows, reports / "depth_metrics.png")
    if curves:
        written["losses_png"] = figures.loss_overview(curves, reports / "losses.png")
    rel = lambda name: f"{reports.name}/{name}"  # noqa: E731  (relative to reports/)
    pictures = [Picture("depth error before / after the depth stage, per video", "depth", rel("depth_metrics.png"),
                        "depth_png" in written),
                Picture("Eq. 1 total loss over the Adam steps, per video", "ground", rel("losses.png"),
                        "losses_png" in written)]
    return pictures, written


def run_item(cfg: ReportConfig, item: Item, inputs, out_dir: pathlib.Path) -> ItemResult:
    from psag.report import browser, page

    reports = pathlib.Path(item.reports)
    contents = _contents(item.params["catalogue"], inputs)
    overview, artifacts = _own_pictures(inputs, reports)
    chromium = browser.find_chromium(cfg.chromium) if cfg.browser_check else None
    shot = (SCREENSHOT, "screenshot of this page in headless Chromium") if chromium else \
        ("#", "no screenshot: Chromium is not installed (scripts/setup.sh installs it) or report.browser_check is off")
    index = write_text(reports.parent / "index.html", page.render(contents, cfg.title, overview, shot))
    artifacts["index"] = index
    artifacts["contents"] = write_json(pathlib.Path(out_dir) / "contents.json", item.params["catalogue"])
    facts: dict = {"browser": "skipped: " + ("report.browser_check is off" if not cfg.browser_check else
                                              f"no Chromium at {cfg.chromium}")}
    if chromium:
        seen = browser.inspect(index, chromium, reports.parent / SCREENSHOT, cfg.screenshot_width)
        artifacts["screenshot"] = reports.parent / SCREENSHOT
        facts["browser"] = seen
        problems = seen["console_errors"] + seen["page_errors"] + seen["failed_requests"] + seen["broken_images"]
        if problems:
            raise ValueError(f"report: {index} shows problems in Chromium: {json.dumps(problems)[:2000]}")
    return ItemResult(artifacts, facts)


def summarize(cfg: ReportConfig, ws: Workspace, results) -> dict:
    catalogue = items(cfg, ws)[0].params["catalogue"]
    pictures = [p for group in ("videos", "scenes") for s in catalogue[group] for p in s["pictures"]]
    result = next(iter(results.values()))
    return {"videos": len(catalogue["videos"]), "scenes": len(catalogue["scenes"]),
            "pictures_present": sum(p["present"] for p in pictures),
            "pictures_missing": sum(not p["present"] for p in pictures),
            "robot_replays": sum(len(s["links"]) for s in catalogue["scenes"]),
            "table1": (ws.reports("evaluate") / "table1.md").is_file(),
            "stages_run": [s["name"] for s in catalogue["stages"] if ws.metrics(s["name"]).is_file()],
            "browser": result.facts.get("browser"), "seconds": result.facts.get("seconds")}


STAGE = Stage(name="report", config=ReportConfig, entry=__name__, items=items, run_item=run_item,
              summarize=summarize)
