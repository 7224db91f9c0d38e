"""One ci-profile demonstration end to end, its ground truth checked against its own renders.

rolling_dough runs in the default test run (about half a minute); the other four tasks' success
checks on the ci profile are marked slow (`pytest -m slow tests/corpus`).
"""
import json
import pathlib

import cv2
import numpy as np
import open3d as o3d
import pytest

import psag.corpus.stage as corpus
from psag.config import load_config
from psag.contracts import EDGES, NODES, open_frames
from psag.corpus.io import WRENCH
from psag.corpus.scene import load_spec
from psag.corpus.stage import MANIFEST
from psag.geometry import pose_matrix
from psag.corpus.world import build_world, hand_mesh

ROOT = pathlib.Path(__file__).resolve().parents[2]


def ci_config():
    return load_config("corpus", corpus.CorpusConfig, ROOT / "params.yaml", profile="ci")


@pytest.fixture(scope="module")
def dough(tmp_path_factory):
    cfg = ci_config()
    root = tmp_path_factory.mktemp("corpus")
    paths = corpus.run_video(cfg, "rolling_dough", root / "data" / "corpus" / "rolling_dough", progress=False,
                             reports_dir=root / "reports" / "corpus")
    return cfg, root, paths


def test_demonstration_succeeds_and_its_artifacts_follow_the_contracts(dough):
    cfg, root, paths = dough
    meta = json.loads(pathlib.Path(paths["meta"]).read_text())
    assert meta["success"]["success"] and meta["success"]["reduction"] >= 0.3 and meta["success"]["pieces"] == 1
    n = meta["frames"]
    assert n == round(cfg.videos["rolling_dough"].seconds * cfg.render.fps)
    depth = open_frames(paths["gt"], "depth", ("frame", "y", "x"), "float32", "m")
    assert depth.shape == (n, cfg.render.height, cfg.render.width)
    open_frames(paths["gt"], "instance", ("frame", "y", "x"), "uint16", "1")
    nodes, edges = NODES.read(paths["nodes"]), EDGES.read(paths["edges"])
    WRENCH.read(paths["wrench"])
    assert set(nodes.column("node").to_pylist()) >= {"right_hand", "rolling_pin", "dough", "board"}
    cap = cv2.VideoCapture(paths["video"])
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == n and int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)) == cfg.render.width
    assert pathlib.Path(root / "reports" / "corpus" / "rolling_dough.png").is_file()
    summary = corpus.summarize(cfg, {"rolling_dough": paths})
    assert summary["rolling_dough"]["success"] and summary["all_succeeded"]
    corpus.write_manifest({"rolling_dough": paths}, root / "manifest.parquet")
    assert MANIFEST.read(root / "manifest.parquet").column("video").to_pylist() == ["rolling_dough"]
    # the pin presses the dough: its edge carries the engine's wrench, pushing the dough down
    pressed = [e for e in edges.to_pylist() if e["src"] == "rolling_pin" and e["dst"] == "dough" and e["contact"]]
    assert len(pressed) > 0 and all(e["force"] is not None for e in pressed)
    assert np.mean([e["force"][2] for e in pressed]) < 0


def test_beside_the_video_lie_its_calibration_and_prompt_as_a_user_gives_them(dough):
    from psag.corpus.reader import CorpusVideo
    cfg, root, paths = dough
    video = CorpusVideo(pathlib.Path(paths["meta"]).parent)
    c = video.calibration()
    K = open_frames(paths["gt"], "intrinsics")[0]     # the renderer's camera, for this check only
    assert np.allclose(c.K, K) and (c.width, c.height) == (cfg.render.width, cfg.render.height)
    assert video.prompt == "table. board. dough. rolling_pin. hand."   # roles of the spec; no bottle, no cup
    assert "prompt" not in json.loads(video.meta_path.read_text())     # one place for it
    assert video.frame_count() == json.loads(video.meta_path.read_text())["frames"]


def test_a_re_render_writes_the_same_bytes(dough, tmp_path):
    # nothing of the run (timings, paths) is in the data: downstream caches survive a re-render
    cfg, root, paths = dough
    first = pathlib.Path(paths["meta"]).parent
    assert "timings_s" not in json.loads(pathlib.Path(paths["meta"]).read_text())
    again = pathlib.Path(corpus.run_video(cfg, "rolling_dough", tmp_path / "rolling_dough", progress=False)["meta"]).parent
    files = sorted(p.relative_to(first) for p in first.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(again) for p in again.rglob("*") if p.is_file())
    assert [f for f in files if (first / f).read_bytes() != (again / f).read_bytes()] == []


def _node_poses(paths) -> dict:
    """(frame, node) -> 4x4 world pose from nodes.parquet."""
    return {(r["frame"], r["node"]): pose_matrix(r["pos_world"], r["quat_world"])
            for r in NODES.read(paths["nodes"]).to_pylist()}


def _gt(paths):
    import zarr
    return zarr.open_group(paths["gt"], mode="r")


def test_depth_of_the_board_top_is_the_ray_plane_distance(dough):
    _, _, paths = dough
    g = _gt(paths)
    spec = load_spec("rolling_dough")
    board = spec.object("board")
    labels = {v: int(k) for k, v in g.attrs["labels"].items()}
    hx, hy = board.size["half"]
    top = board.pos[2]
    checked = 0
    for f in (0, g["depth"].shape[0] - 1):
        K, T = g["intrinsics"][f].astype(float), g["world_from_camera"][f].astype(float)
        h, w = g["depth"].shape[1:]
        u, v = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
        d = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1) @ T[:3, :3].T
        t = (top - T[2, 3]) / d[..., 2]
        hit = T[:3, 3] + d * t[..., None]
        on_top = (np.abs(hit[..., 0] - board.pos[0]) < hx - 0.005) & (np.abs(hit[..., 1] - board.pos[1]) < hy - 0.005)
        sel = on_top & (g["instance"][f] == labels["board"])
        assert sel.sum() > 50
        np.testing.assert_allclose(g["depth"][f][sel], t[sel], atol=1e-4)
        checked += sel.sum()
    assert checked > 100


def test_masks_lie_inside_the_projected_geometry(dough):
    cfg, _, paths = dough
    g = _gt(paths)
    spec = load_spec("rolling_dough")
    world = build_world(spec, cfg, cfg.videos["rolling_dough"].seed, "rolling_dough")
    nodes = _node_poses(paths)
    labels = {v: int(k) for k, v in g.attrs["labels"].items()}
    last = g["depth"].shape[0] - 1
    for f in (0, last):
        K, T = g["intrinsics"][f].astype(float), g["world_from_camera"][f].astype(float)
        cw = np.linalg.inv(T)
        rvec, _ = cv2.Rodrigues(cw[:3, :3])
        h, w = g["depth"].shape[1:]
        for name in ("board", "rolling_pin", "table"):
            mesh = world.geometry[name].mesh
            P = nodes[(f, name)]
            v = np.asarray(mesh.vertices) @ P[:3, :3].T + P[:3, 3]
            px, _ = cv2.projectPoints(v, rvec, cw[:3, 3], K, None)
            px = px.reshape(-1, 2)
            sil = np.zeros((h, w), np.uint8)
            for tri in np.asarray(mesh.triangles):     # only in front of the camera
                if np.all((v[tri] @ cw[:3, :3].T + cw[:3, 3])[:, 2] > 0.01):
                    cv2.fillConvexPoly(sil, np.round(px[tri] * 16 - 8).astype(np.int32), 1, cv2.LINE_8, 4)
            sil = cv2.dilate(sil, np.ones((3, 3), np.uint8))   # one pixel of rasterization slack
            mask = g["instance"][f] == labels[name]
            assert mask.sum() > 10, name
            assert (mask & (sil == 0)).sum() == 0, f"{name} frame {f}: mask outside its projection"


def test_contact_edges_agree_with_distances_from_the_particles(dough):
    cfg, _, paths = dough
    g = _gt(paths)
    spec = load_spec("rolling_dough")
    world = build_world(spec, cfg, cfg.videos["rolling_dough"].seed, "rolling_dough")
    nodes = _node_poses(paths)
    edges = EDGES.read(paths["edges"]).to_pylist()
    radius = g["particles"].attrs["spacing_m"] / 2
    thr = cfg.gt.contact_threshold_m
    seen = {True: 0, False: 0}
    for f in range(0, g["particles"].shape[0], 3):
        x = g["particles"][f]
        for name in ("rolling_pin", "board", "table"):
            mesh = o3d.t.geometry.TriangleMesh.from_legacy(world.geometry[name].mesh)
            mesh.transform(nodes[(f, name)])
            scene = o3d.t.geometry.RaycastingScene()
            scene.add_triangles(mesh)
            d = float(scene.compute_distance(o3d.core.Tensor(x.astype(np.float32))).numpy().min()) - radius
            e = [r for r in edges if r["frame"] == f and {r["src"], r["dst"]} == {name, "dough"}
                 and r["relation"] == "contact"]
            if abs(d - thr) < 5e-4:
                continue   # too close to the threshold to call
            in_contact = d <= thr
            seen[in_contact] += 1
            if in_contact:
                assert len(e) == 1 and e[0]["contact"], f"frame {f} {name}: distance {d:.4f} m"
                assert e[0]["min_distance"] == pytest.approx(d, abs=1e-4)
            else:
                assert len(e) == 0 or not e[0]["contact"]
    assert seen[True] > 0 and seen[False] > 0


@pytest.mark.slow
@pytest.mark.parametrize("video", ["cutting_avocado", "cutting_vegetable", "pouring_liquid", "slicing_pizza"])
def test_every_demonstration_succeeds_on_the_ci_profile(tmp_path, video):
    paths = corpus.run_video(ci_config(), video, tmp_path / video, progress=False)
    meta = json.loads(pathlib.Path(paths["meta"]).read_text())
    assert meta["success"]["success"], meta["success"]
