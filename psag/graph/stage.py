"""Stage `graph`: the Parquet PSAG of every demonstration video.

run_video writes data/graph/<video>/ (data/graph_<source>/<video>/ for the comparison source): nodes.parquet, edges.parquet, subtasks.parquet (the PSAG
contracts; nodes carry the retrieved shape, subtasks their goal relations), metrics.json (against
the corpus's ground truth where the video has one, else saying the evaluation was skipped); and
reports/graph/<video>_<source>_graph.png (the graph over the video at key frames) and
<video>_<source>_contacts.png (the contact timeline).
"""
from __future__ import annotations

import json
import pathlib
import time

from psag import evaluation
from psag.config import to_plain
from psag.contracts import EDGES, NODES, SUBTASKS, write_json
from psag.determinism import pin
from psag.graph.config import GraphConfig
from psag.shapes.config import library_dir
from psag.shapes.novelty import check_corpus_video
from psag.stage import Item, ItemResult, Stage, StageError, Workspace


def video_params(cfg: GraphConfig, video: str) -> dict:
    p = to_plain(cfg)
    p.pop("compare_source")  # what else the stage builds does not change this build
    p["video"] = video
    return p


def items(cfg: GraphConfig, ws: Workspace) -> list[Item]:
    """Per build (graph.source into data/graph, graph.compare_source into data/graph_<source>) and
    video: its corpus folder (with the depth source: its depth and perceive folders too) and the
    shape library. The ground-truth build is left out for a video without ground truth (a user's)."""
    from psag.corpus.reader import CorpusVideo, corpus_videos, user_videos

    builds = cfg.builds()
    users = set(user_videos(ws))
    out = []
    for c in builds:
        data = ws.data("graph") if c is cfg else ws.data(f"graph_{c.source}")
        for v in corpus_videos(ws):
            video = CorpusVideo(ws.data("corpus") / v)
            if c.source == "gt" and (v in users or (video.meta_path.is_file() and not video.has_ground_truth)):
                continue
            inputs = {"corpus": ws.data("corpus") / v, "shapes": library_dir(ws)}
            if c.source == "depth":
                inputs.update(depth=ws.data("depth") / v, perceive=ws.data("perceive") / v)
            out.append(Item(id=v, params=video_params(c, v), inputs=inputs, out_dir=data / v,
                            build=c.source if len(builds) > 1 else "", reports=ws.reports("graph")))
    return out


def check(cfg: GraphConfig, ws: Workspace) -> None:
    """The shape library is the shapes stage's output; graph never builds it itself."""
    from psag.shapes.train import LIBRARY_FILES
    shapes = library_dir(ws)
    missing = [f for f in LIBRARY_FILES if not (shapes / f).is_file()]
    if missing:
        raise StageError(f"graph: no shape library at {shapes} ({', '.join(missing)} missing); "
                         "run the shapes stage first (psag run shapes)")


def run_item(cfg: GraphConfig, item: Item, inputs, out_dir: pathlib.Path) -> ItemResult:
    build = next(c for c in cfg.builds() if c.source == item.params["source"])
    # the library must not hold this video's objects: checked here, where it is used (psag.shapes.novelty)
    check_corpus_video(inputs["shapes"], inputs["corpus"], item.id)
    return run_video(build, item.id, inputs, out_dir, item.reports)


def run_video(cfg: GraphConfig, video_id: str, inputs, out_dir: pathlib.Path, reports: pathlib.Path,
              progress: bool = True) -> ItemResult:
    from psag.corpus.reader import CorpusVideo
    from psag.depth.reader import DepthStore
    from psag.graph import figures, metrics, tables
    from psag.graph.build import build_graph
    from psag.graph.points import load_observation
    from psag.graph.retrieval import Retriever
    from psag.perception.reader import PerceptStore

    pin()
    t0 = time.perf_counter()
    corpus_dir = inputs["corpus"]
    video = CorpusVideo(corpus_dir, video_id)
    depth, percept = (DepthStore(inputs["depth"]), PerceptStore(inputs["perceive"])) if cfg.source == "depth" else (None, None)
    obs = load_observation(video, cfg.source, cfg.voxel_m, cfg.min_points, depth, percept,
                           support_label=cfg.support_label or None)
    retriever = Retriever.load(inputs["shapes"])
    g = build_graph(obs, cfg, retriever, progress)
    t_build = time.perf_counter() - t0
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"nodes": out_dir / "nodes.parquet", "edges": out_dir / "edges.parquet",
             "subtasks": out_dir / "subtasks.parquet", "metrics": out_dir / "metrics.json"}
    # the ground truth's world and an anchored estimate's are z-up with the table top at z = 0
    NODES.write(tables.node_rows(g, "table" if cfg.source == "gt" or obs.anchored else "camera0"), paths["nodes"])
    EDGES.write(tables.edge_rows(g), paths["edges"])
    SUBTASKS.write(tables.subtask_rows(g), paths["subtasks"])
    # evaluation, after the estimate and only where the video has ground truth
    rename, m = None, {"nodes": len(g.states), "frames": len(g.times)}
    if video.has_ground_truth:
        align, rename = metrics.gt_alignment(obs, video) if cfg.source == "depth" else (None, None)
        m = metrics.evaluate(g, paths["nodes"], paths["edges"], corpus_dir, cfg.min_subtask_frames, align, rename)
    m.update(source=cfg.source, backend=_backend(cfg, percept), evaluation=evaluation.status(video.has_ground_truth),
             icp_residual_m={n: round(sum(r) / len(r), 5) for n, r in g.residuals.items()},
             retrieval={n: v for n, v in g.retrieval.items() if "." not in n})
    write_json(paths["metrics"], m)
    rgb = figures.read_video(video.video_path)
    paths["graph_png"] = reports / f"{video_id}_{cfg.source}_graph.png"
    paths["contacts_png"] = reports / f"{video_id}_{cfg.source}_contacts.png"
    figures.graph_over_frames(g, obs, rgb, figures.key_frames(g, cfg.key_frames), paths["graph_png"])
    truth = metrics.true_contacts(g, video, rename) if video.has_ground_truth else {}
    figures.contact_timeline(g, truth, paths["contacts_png"])
    # the build's seconds are a fact of the cached record, not of metrics.json (stable bytes)
    return ItemResult(paths, {"build_seconds": round(t_build, 2)})


def _backend(cfg: GraphConfig, percept) -> str:
    """The perception the graph was built from: the perceive backend, or the ground truth itself."""
    return str(percept.attrs.get("backend")) if cfg.source == "depth" else "ground truth"


def summary(cfg: GraphConfig, ws: Workspace, results) -> dict:
    """graph.json: per perception source (`gt`, or `depth_<perceive backend>`), per video, its metrics
    (the entries of sources not built now are kept; build seconds are the flow's timings)."""
    path = ws.metrics("graph")
    out = json.loads(path.read_text()) if path.exists() else {}
    out = {k: v for k, v in out.items() if k == "gt" or k.startswith("depth_")}   # the unnamed `depth` of old
    built: dict[str, dict] = {}
    for r in results.values():
        m = json.loads(pathlib.Path(r.artifacts["metrics"]).read_text())
        source = m["source"] if m["source"] == "gt" else f"{m['source']}_{m['backend']}"
        built.setdefault(source, {})[pathlib.Path(r.artifacts["metrics"]).parent.name] = m
    out.update({source: dict(sorted(videos.items())) for source, videos in built.items()})
    return out


STAGE = Stage(name="graph", config=GraphConfig, entry=__name__, items=items, run_item=run_item,
              summarize=summary, check=check)
