"""The ci profile exercises a real PSAG: the graph of every ci video, from perceived depth and from
ground-truth perception, keeps the scene's tool, object and receptacle.

The expectation is the scene spec's roles, read here (evaluation) from meta.json's
`roles_for_evaluation_only`; a perceived node counts as the true object the graph metrics match it to
(metrics.json `kept.<node>.true_object`), a ground-truth piece ('cucumber.2') as its body.
Each video runs corpus -> perceive -> depth -> graph on the ci profile in a temporary workspace (the
shape library once per module); rolling_dough is in the default test run, the other four are slow
(`pytest -m slow tests/graph/test_ci_graph.py`). A video the ci perception still fails would be a
strict xfail (DEPTH_MISSES); none is.
"""
import json
import pathlib

import pytest

from psag import stages
from psag.stage import Workspace

ROOT = pathlib.Path(__file__).resolve().parents[2]
VIDEOS = ["cutting_avocado", "cutting_vegetable", "pouring_liquid", "rolling_dough", "slicing_pizza"]
ROLES = ("tool", "object", "receptacle")


def run_stage(name: str, ws: Workspace, videos: list[str] | None) -> None:
    """One ci stage over the wanted items, in process, without the flow (its items in order)."""
    stage = stages.get(name)
    cfg = ws.config(name, stage.config)
    if stage.check:
        stage.check(cfg, ws)
    for item in stage.items(cfg, ws):
        if videos is None or item.id in videos:
            stage.run_item(cfg, item, item.inputs, item.out_dir)


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    ws = Workspace(tmp_path_factory.mktemp("ci"), ROOT / "params.yaml", "ci")
    run_stage("shapes", ws, None)
    return ws


def expected_roles(ws: Workspace, video: str) -> dict[str, str]:
    roles = json.loads((ws.data("corpus") / video / "meta.json").read_text())["roles_for_evaluation_only"]
    return {r: roles[r][0] for r in ROLES}


def kept_true_objects(metrics_path: pathlib.Path) -> set[str]:
    """The true objects behind the kept nodes (a perceived track's match, a piece's body); a node the
    evaluation matches to nothing counts for nothing, whatever its label."""
    kept = json.loads(metrics_path.read_text())["kept"]
    return {k["true_object"].split(".")[0] for k in kept.values() if k.get("true_object")}


@pytest.fixture(scope="module")
def built(workspace):
    """video -> its ci workspace once corpus, perceive, depth and graph (both sources) have run."""
    done = set()

    def build(video: str) -> Workspace:
        if video not in done:
            for stage in ("corpus", "perceive", "depth", "graph"):
                run_stage(stage, workspace, [video])
            done.add(video)
        return workspace
    return build


# Mended limits of the ci perception (a contact carries interaction once it lasts 3 frames, gaps of one
# frame allowed): the water stream is kept though all border (psag.graph.points), the dough under its
# pin passes interaction on to the board (material a moving body presses on), the hand's two tracks are
# one (psag.graph.tracks), the ci contact threshold covers what cleaning drops at a depth edge, and
# cutting_avocado's knife is kept: the false detection under the table that started its second track
# early is background (psag.graph.tracks.drop_below_support), so its two tracks are one, and the
# hand-knife distance flickering about the threshold is one contact with one-frame gaps.
DEPTH_MISSES: dict[str, str] = {}


def case(video: str, misses: dict[str, str]):
    marks = [] if video == "rolling_dough" else [pytest.mark.slow]
    if video in misses:
        marks.append(pytest.mark.xfail(strict=True, reason=misses[video]))
    return pytest.param(video, marks=marks)


def assert_keeps_roles(ws: Workspace, folder: str, video: str) -> None:
    want = expected_roles(ws, video)
    kept = kept_true_objects(ws.data(folder) / video / "metrics.json")
    missing = {r: o for r, o in want.items() if o not in kept}
    assert not missing, f"{folder}/{video}: {missing} dropped (kept {sorted(kept)})"


@pytest.mark.parametrize("video", [case(v, DEPTH_MISSES) for v in VIDEOS])
def test_the_ci_depth_graph_keeps_the_tool_object_and_receptacle(built, video):
    assert_keeps_roles(built(video), "graph", video)


@pytest.mark.parametrize("video", [case(v, {}) for v in VIDEOS])
def test_the_ci_ground_truth_graph_keeps_the_tool_object_and_receptacle(built, video):
    assert_keeps_roles(built(video), "graph_gt", video)
