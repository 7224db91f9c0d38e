"""The graph stage's interface to the spine: list, cache key, run one video, summarize.

run_video writes data/graph/<video>/ (data/graph_<source>/<video>/ for the comparison source): nodes.parquet, edges.parquet, subtasks.parquet (the PSAG
contracts; nodes carry the retrieved shape, subtasks their goal relations), metrics.json (against
the corpus's ground truth); and reports/graph/<video>_<source>_graph.png (the
graph over the video at key frames) and <video>_<source>_contacts.png (the contact timeline).
"""
from __future__ import annotations

import json
import pathlib
import time

from psag.config import to_plain
from psag.contracts import EDGES, NODES, SUBTASKS, write_json
from psag.determinism import pin
from psag.graph.config import GraphConfig


def list_videos(corpus_cfg) -> list[str]:
    return sorted(corpus_cfg.videos)


def video_params(cfg: GraphConfig, video: str) -> dict:
    p = to_plain(cfg)
    p.pop("compare_source")  # what else the stage builds does not change this build
    p["video"] = video
    return p


def shapes_params(cfg: GraphConfig, corpus_cfg) -> dict:
    """What the shape library depends on: its settings and the corpus objects it must differ from."""
    return {"library": to_plain(cfg.library), "encoder": to_plain(cfg.encoder), "corpus_videos": to_plain(corpus_cfg.videos)}


def input_dirs(cfg: GraphConfig, root: pathlib.Path, video: str) -> list[pathlib.Path]:
    dirs = [root / "data" / "corpus" / video]
    if cfg.source == "depth":
        dirs += [root / "data" / "depth" / video, root / "data" / "perceive" / video]
    return dirs


def run_video(cfg: GraphConfig, video: str, root: pathlib.Path, out_dir: pathlib.Path, progress: bool = True) -> dict[str, str]:
    from psag.graph import figures, metrics, tables
    from psag.graph.build import build_graph
    from psag.graph.points import load_observation
    from psag.graph.retrieval import Retriever

    pin()
    t0 = time.perf_counter()
    corpus_dir = root / "data" / "corpus" / video
    obs = load_observation(video, cfg.source, corpus_dir, cfg.voxel_m, cfg.min_points,
                           root / "data" / "depth" / video, root / "data" / "perceive" / video,
                           support_label=cfg.support_label or None)
    retriever = Retriever.load(root / cfg.shapes_dir)
    g = build_graph(obs, cfg, retriever, progress)
    t_build = time.perf_counter() - t0
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"nodes": out_dir / "nodes.parquet", "edges": out_dir / "edges.parquet",
             "subtasks": out_dir / "subtasks.parquet", "metrics": out_dir / "metrics.json"}
    NODES.write(tables.node_rows(g), paths["nodes"])
    EDGES.write(tables.edge_rows(g), paths["edges"])
    SUBTASKS.write(tables.subtask_rows(g), paths["subtasks"])
    stale = out_dir / "goals.json"             # written by earlier versions, before subtasks carried the goals
    if stale.exists():
        stale.unlink()
    align, rename = metrics.gt_alignment(obs, corpus_dir) if cfg.source == "depth" else (None, None)
    m = metrics.evaluate(g, paths["nodes"], paths["edges"], corpus_dir, cfg.min_subtask_frames, align, rename)
    m.update(source=cfg.source, build_seconds=round(t_build, 2),
             icp_residual_m={n: round(sum(r) / len(r), 5) for n, r in g.residuals.items()},
             retrieval={n: v for n, v in g.retrieval.items() if "." not in n})
    write_json(paths["metrics"], m)
    reports = root / "reports" / "graph"
    rgb = figures.read_video(corpus_dir / "video.mp4")
    paths["graph_png"] = reports / f"{video}_{cfg.source}_graph.png"
    paths["contacts_png"] = reports / f"{video}_{cfg.source}_contacts.png"
    figures.graph_over_frames(g, obs, rgb, figures.key_frames(g, cfg.key_frames), paths["graph_png"])
    truth = {}
    for e in EDGES.read(corpus_dir / "edges.parquet").to_pylist():
        back = {v: k for k, v in (rename or {}).items()}
        src, dst = back.get(e["src"], e["src"]), back.get(e["dst"], e["dst"])
        if e["relation"] == "contact" and e["contact"] and src in g.states and dst in g.states:
            truth.setdefault(frozenset((src, dst)), set()).add(e["frame"])
    figures.contact_timeline(g, truth, paths["contacts_png"])
    return {k: str(v) for k, v in paths.items()}


def summarize(cfg: GraphConfig, results: dict[str, dict], previous: dict | None = None) -> dict:
    """graph.json: per perception source, per video, the metrics (other sources' entries are kept)."""
    out = dict(previous or {})
    out[cfg.source] = {v: json.loads(pathlib.Path(p["metrics"]).read_text()) for v, p in sorted(results.items())}
    return out
