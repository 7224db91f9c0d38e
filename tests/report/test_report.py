"""The report page over a workspace where a few stages ran (their real committed pictures and
metrics), opened in headless Chromium when it is installed."""
import csv
import html.parser
import json
import pathlib
import shutil

import pytest
import yaml

from psag.ground.tables import LOSSES
from psag.report import browser
from psag.report.config import ReportConfig
from psag.report.stage import STAGE
from psag.stage import Workspace

REPO = pathlib.Path(__file__).resolve().parents[2]
VIDEOS = ["cutting_avocado", "pouring_liquid"]
SCENE = "slicing_pizza_flatbread"
TABLE1 = "# Table I\n\n| task | psag | yodo |\n|---|---|---|\n| cutting_avocado | 0.75 [0.30, 0.95] | 0.25 |\n"


class _Tags(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.imgs, self.links, self.tables = [], [], 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.imgs += [a["src"]] if tag == "img" else []
        self.links += [a["href"]] if tag == "a" else []
        self.tables += tag == "table"


def _loss_rows():
    return [{"subtask": s, "iteration": i, "C": 1.0 / (i + 1), "separation": 0.0, "D": 0.1 * s, "E": 0.01,
             "total": 1.0 / (i + 1) + 0.1 * s + 0.01, "grad_norm": None if i == 2 else 0.5}
            for s in (1, 0) for i in range(3)]   # written out of order: the plot data sorts them


@pytest.fixture
def ws(tmp_path):
    """corpus, perceive, depth and graph ran (two videos); ground ran on one; transfer, evaluate not."""
    params = yaml.safe_load((REPO / "params.yaml").read_text())
    params["corpus"]["videos"] = {v: params["corpus"]["videos"][v] for v in VIDEOS}
    params["transfer"]["scenes"] = [SCENE]
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    (tmp_path / "reports/metrics").mkdir(parents=True)
    for stage in ("corpus", "perceive", "depth", "graph"):
        shutil.copy(REPO / "reports/metrics" / f"{stage}.json", tmp_path / "reports/metrics" / f"{stage}.json")
        (tmp_path / "reports" / stage).mkdir()
        for pic in (REPO / "reports" / stage).glob("*.png"):
            if any(pic.name.startswith(v + "_") or pic.stem == v for v in VIDEOS):
                shutil.copy(pic, tmp_path / "reports" / stage / pic.name)
    LOSSES.write(_loss_rows(), tmp_path / "data/ground/pouring_liquid/losses.parquet")
    return Workspace(tmp_path, tmp_path / "params.yaml", "default")


def _run(ws, **cfg):
    cfg = ReportConfig(**{"browser_check": False, **cfg})
    (item,) = STAGE.items(cfg, ws)
    out = ws.data("report")
    out.mkdir(parents=True, exist_ok=True)
    return STAGE.run_item(cfg, item, item.inputs, out)


def _expected_pictures(ws):
    return sorted(p.relative_to(ws.root / "reports").as_posix() for stage in ("corpus", "perceive", "depth", "graph")
                  for p in (ws.root / "reports" / stage).glob("*.png"))


def test_page_shows_every_picture_present_and_names_what_has_not_run(ws):
    result = _run(ws)
    page = (ws.root / "reports/index.html").read_text()
    tags = _Tags()
    tags.feed(page)
    own = ["report/depth_metrics.png", "report/losses.png"]   # ground ran on one video: its loss overview
    assert sorted(tags.imgs) == sorted(_expected_pictures(ws) + own)
    assert all((ws.root / "reports" / src).is_file() for src in tags.imgs)
    assert len(_expected_pictures(ws)) == 2 * (3 + 4)   # frames, masks, depth; graph and contacts x 2 sources
    # ground's pictures, transfer's and the robot replay are named as not run
    for caption, stage in (("grounded force against the recorded wrench", "ground"),
                           ("fused cloud with the fitted objects", "transfer"), ("robot replay", "execute")):
        assert f"{caption}" in page and f"not run yet (stage <code>{stage}</code>)" in page
    assert "Table I: not run yet" in page
    assert result.artifacts["index"] == ws.root / "reports/index.html"
    # the stages table: a commit and the params hash of every stage that ran
    for stage in ("corpus", "perceive", "depth", "graph"):
        assert f'href="metrics/{stage}.json"' in page


def test_loss_plot_data_is_the_ground_table_in_step_order(ws):
    _run(ws)
    with open(ws.root / "reports/plots/losses/pouring_liquid.csv") as f:
        rows = list(csv.DictReader(f))
    want = sorted(_loss_rows(), key=lambda r: (r["subtask"], r["iteration"]))
    assert [int(r["step"]) for r in rows] == list(range(len(want)))
    assert [(int(r["subtask"]), int(r["iteration"]), float(r["total"])) for r in rows] == \
        [(w["subtask"], w["iteration"], w["total"]) for w in want]
    with open(ws.root / "reports/plots/depth.csv") as f:
        depth = {r["video"]: r for r in csv.DictReader(f)}
    (section,) = json.loads((ws.root / "reports/metrics/depth.json").read_text()).values()   # one backend ran
    assert float(depth["cutting_avocado"]["abs_rel_after"]) == section["cutting_avocado"]["after"]["abs_rel"]


def test_table1_and_a_second_run_give_the_same_bytes(ws):
    (ws.root / "reports/evaluate").mkdir(parents=True)
    (ws.root / "reports/evaluate/table1.md").write_text(TABLE1)
    _run(ws)
    first = (ws.root / "reports/index.html").read_bytes()
    tags = _Tags()
    tags.feed(first.decode())
    assert "<td>0.75 [0.30, 0.95]</td>" in first.decode() and "Table I: not run yet" not in first.decode()
    _run(ws)
    assert (ws.root / "reports/index.html").read_bytes() == first


def test_page_renders_when_nothing_ran(tmp_path):
    shutil.copy(REPO / "params.yaml", tmp_path / "params.yaml")
    _run(Workspace(tmp_path, tmp_path / "params.yaml", "default"))
    page = (tmp_path / "reports/index.html").read_text()
    tags = _Tags()
    tags.feed(page)
    assert tags.imgs == [] and page.count("not run yet") > 10


CHROMIUM = browser.find_chromium(ReportConfig().chromium)


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (scripts/setup.sh installs it)")
def test_page_loads_in_headless_chromium_with_every_image_and_a_screenshot(ws):
    (ws.root / "reports/evaluate").mkdir(parents=True)
    (ws.root / "reports/evaluate/table1.md").write_text(TABLE1)
    seen = _run(ws, browser_check=True).facts["browser"]
    assert seen["console_errors"] == [] and seen["page_errors"] == [] and seen["failed_requests"] == []
    assert seen["broken_images"] == [] and seen["images"] == len(_expected_pictures(ws)) + 2
    assert seen["tables"] >= 2   # Table I and the stages' table
    shot = ws.root / "reports/report/screenshot.jpg"
    assert shot.read_bytes()[:3] == b"\xff\xd8\xff"   # a JPEG
    tags = _Tags()
    tags.feed((ws.root / "reports/index.html").read_text())
    assert "report/screenshot.jpg" in tags.links


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (scripts/setup.sh installs it)")
def test_a_picture_gone_before_the_page_opens_fails_the_report(ws):
    cfg = ReportConfig(browser_check=True)
    (item,) = STAGE.items(cfg, ws)
    (ws.root / "reports/corpus/pouring_liquid.png").unlink()   # listed, then gone: a broken image
    with pytest.raises(ValueError, match="corpus/pouring_liquid.png"):
        STAGE.run_item(cfg, item, item.inputs, ws.data("report"))


def test_robot_replays_and_evaluation_pictures_are_linked(ws):
    pic = REPO / "reports/corpus/pouring_liquid.png"   # any real PNG stands for the stages' pictures
    (ws.root / "reports/execute").mkdir(parents=True)
    shutil.copy(pic, ws.root / "reports/execute" / f"{SCENE}-s0_psag.png")
    (ws.root / "reports/evaluate").mkdir(parents=True)
    shutil.copy(pic, ws.root / "reports/evaluate/success.png")
    replay = ws.root / "data/execute" / f"{SCENE}-s0" / "psag" / "meshcat.html"
    replay.parent.mkdir(parents=True)
    replay.write_text("<html></html>")
    _run(ws)
    tags = _Tags()
    tags.feed((ws.root / "reports/index.html").read_text())
    assert f"execute/{SCENE}-s0_psag.png" in tags.imgs and "evaluate/success.png" in tags.imgs
    assert f"../data/execute/{SCENE}-s0/psag/meshcat.html" in tags.links
    assert (ws.root / "reports" / f"../data/execute/{SCENE}-s0/psag/meshcat.html").resolve() == replay.resolve()
