"""Estimation never opens ground truth: perceive -> depth -> graph on a ci corpus video whose gt.zarr
and ground-truth Parquet files were removed, and on a user's video (a ci render re-encoded by the
test and filed by `psag ingest`), each give a PSAG, with every stage's evaluation reported as skipped.

Perception is a stand-in for a perceiving backend (tests/corpus/replay.py): the oracle's percepts,
recorded while the ground truth was still there, handed back for the same frames; it checks that the
stage gave it the calibration file's intrinsics and the prompt file's categories.
"""
import dataclasses
import json
import pathlib
import shutil

import cv2
import numpy as np
import pytest
import yaml

from psag import stages
from psag.cli import main
from psag.contracts import EDGES, NODES, SUBTASKS, read_frames
from psag.corpus.prompt import parse_prompt
from psag.corpus.scene import load_spec
from psag.determinism import pin
from psag.evaluation import SKIPPED
from psag.perception.backends import BACKENDS
from psag.perception.backends.oracle import OracleBackend
from psag.perception.config import PerceiveConfig
from psag.perception.video import read_video
from psag.stage import Workspace
from tests.corpus import replay

ROOT = pathlib.Path(__file__).resolve().parents[2]
VIDEO = "rolling_dough"


def run_stage(name: str, ws: Workspace, video: str, cfg=None) -> list:
    """One ci stage's items of `video`, in process (no flow); returns the items run."""
    stage = stages.get(name)
    cfg = cfg or ws.config(name, stage.config)
    if stage.check:
        stage.check(cfg, ws)
    chosen = [item for item in stage.items(cfg, ws) if item.id == video]
    for item in chosen:
        stage.run_item(cfg, item, item.inputs, item.out_dir)
    return chosen


@pytest.fixture(scope="module")
def ws(tmp_path_factory):
    """A ci workspace with the shape library and one render; the oracle's percepts of the render recorded."""
    ws = Workspace(tmp_path_factory.mktemp("nogt"), ROOT / "params.yaml", "ci")
    run_stage("shapes", ws, "library")
    run_stage("corpus", ws, VIDEO)
    folder = ws.data("corpus") / VIDEO
    cfg = ws.config("perceive", PerceiveConfig)
    pin(cfg.seed)
    video = read_video(folder, VIDEO)
    frames = OracleBackend(cfg).perceive(video, progress=False)
    # the independent expectations: the renderer's camera and the spec's objects of interest
    replay.RECORDED.update(frames=frames, K=read_frames(folder / "gt.zarr", "intrinsics")[0],
                           labels=parse_prompt(load_spec(VIDEO, VIDEO).detection_prompt()),
                           shape=(len(video.frames), *video.shape))
    return ws


@pytest.fixture
def replay_backend(monkeypatch):
    monkeypatch.setitem(BACKENDS, "replay", "tests.corpus.replay:ReplayBackend")


def perceive_depth_graph(ws: Workspace, video: str) -> dict:
    """perceive (the stand-in backend), depth and graph of one video; their metrics.json."""
    cfg = dataclasses.replace(ws.config("perceive", PerceiveConfig), backend="replay")
    run_stage("perceive", ws, video, cfg)
    run_stage("depth", ws, video)
    builds = run_stage("graph", ws, video)
    assert [b.params["source"] for b in builds] == ["depth"]      # no ground-truth build without ground truth
    return {s: json.loads((ws.data(s) / video / "metrics.json").read_text()) for s in ("perceive", "depth", "graph")}


def check_psag(ws: Workspace, video: str, metrics: dict) -> None:
    for stage, m in metrics.items():
        assert m["evaluation"] == SKIPPED, stage
        assert m["backend"] == "replay", stage
    assert "depth_abs_rel" not in metrics["perceive"] and "after" not in metrics["depth"]
    assert "position_error_m" not in metrics["graph"]
    out = ws.data("graph") / video
    nodes = NODES.read(out / "nodes.parquet").to_pylist()
    EDGES.read(out / "edges.parquet"), SUBTASKS.read(out / "subtasks.parquet")
    roles = {r["node"]: r["role"] for r in nodes}
    assert "hand" in roles.values() and len(set(roles.values())) >= 3, roles
    assert (ws.reports("graph") / f"{video}_depth_graph.png").is_file()


def test_a_corpus_video_without_its_ground_truth_gives_a_psag(ws, replay_backend):
    folder = ws.data("corpus") / VIDEO
    shutil.rmtree(folder / "gt.zarr")
    for p in folder.glob("*.parquet"):
        p.unlink()
    assert sorted(p.name for p in folder.iterdir()) == ["calibration.yaml", "contact_sheet.png", "meta.json",
                                                         "prompt.txt", "video.mp4"]
    check_psag(ws, VIDEO, perceive_depth_graph(ws, VIDEO))


def test_a_users_video_is_ingested_and_taken_through_the_stages(ws, replay_backend, tmp_path):
    # the user's files: the render re-encoded (MJPG in AVI), intrinsics as fx, fy, cx, cy
    cap = cv2.VideoCapture(str(ws.data("corpus") / VIDEO / "video.mp4"))
    fps, frames = cap.get(cv2.CAP_PROP_FPS), []
    while (f := cap.read())[0]:
        frames.append(f[1])
    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(tmp_path / "my_video.avi"), cv2.VideoWriter_fourcc(*"MJPG"), fps, (w, h))
    for f in frames:
        writer.write(f)
    writer.release()
    K = replay.RECORDED["K"]
    (tmp_path / "K.yaml").write_text(yaml.safe_dump({"width": w, "height": h, "fx": float(K[0, 0]), "fy": float(K[1, 1]),
                                                     "cx": float(K[0, 2]), "cy": float(K[1, 2])}))
    prompt = " ".join(f"{c}." for c in replay.RECORDED["labels"])
    assert main(["ingest", str(tmp_path / "my_video.avi"), "--prompt", prompt, "--intrinsics", str(tmp_path / "K.yaml"),
                 "--root", str(ws.root), "--params", str(ROOT / "params.yaml")]) == 0
    run_stage("corpus", ws, "my_video")
    folder = ws.data("corpus") / "my_video"
    assert sorted(p.name for p in folder.iterdir()) == ["calibration.yaml", "meta.json", "prompt.txt", "video.mp4"]
    assert json.loads((folder / "meta.json").read_text())["frames"] == len(frames)
    check_psag(ws, "my_video", perceive_depth_graph(ws, "my_video"))
    # the default backend, the oracle, refuses it by name
    from psag.perception.errors import PerceptionError
    with pytest.raises(PerceptionError, match=r"video .my_video.: the oracle backend passes ground truth .* there is none"):
        run_stage("perceive", ws, "my_video")
    np.testing.assert_array_equal(read_frames(ws.data("perceive") / "my_video" / "percept.zarr", "rgb").shape[1:3], (h, w))
