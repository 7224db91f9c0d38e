"""Stage `ground`: learning to simulate (paper Sec. III-B) on every video with a PSAG.

Items are the videos with a PSAG in data/<source>/<video>/ (source `graph`, and `graph_gt` when
configured: the upper bound of ground-truth perception). Each writes data/ground/<video>/
(data/ground_gt/<video>/ for graph_gt): the augmented PSAG (nodes, edges, subtasks: the
contracts' tables, actuated nodes' poses grounded, edges' force and torque filled), twists.parquet
(reference and optimized twists), losses.parquet (the terms of Eq. 1 per subtask and iteration),
wrench.parquet (the twin's wrench per action step and collider), metrics.json (the terms before and
after, the twin's size and what it derived, and, where the corpus video has ground truth, the
evaluation: force against the recorded wrench, replays in the corpus's own scene); and
reports/ground/<video>[_gt]_loss.png, <video>[_gt]_force.png.
"""
from __future__ import annotations

import json
import pathlib
import time

import numpy as np

from psag.config import to_plain
from psag.contracts import EDGES, NODES, SUBTASKS, write_json
from psag.ground.config import SOURCES, GroundConfig
from psag.determinism import pin
from psag.stage import Item, ItemResult, Stage, Workspace, require

EVAL_FILES = ("meta.json", "wrench.parquet", "nodes.parquet")


def _build(source: str) -> str:
    return "" if source == "graph" else source.removeprefix("graph_")


def _library(ws: Workspace) -> pathlib.Path:
    """The shape library the graph stage retrieved from (the shapes stage's output of this profile)."""
    from psag.shapes.config import ShapesConfig
    return ws.root / ws.config("shapes", ShapesConfig).dir / "library.npz"


def items(cfg: GroundConfig, ws: Workspace) -> list[Item]:
    from psag.corpus.scene import spec_path

    out = []
    plain = to_plain(cfg)
    for source in cfg.sources:
        root = ws.data(source)
        videos = sorted(p.name for p in root.iterdir() if (p / "nodes.parquet").is_file()) if root.is_dir() else []
        for video in videos:
            inputs = {"psag": root / video, "shapes": _library(ws)}
            corpus = ws.data("corpus") / video
            if cfg.evaluate and all((corpus / f).is_file() for f in EVAL_FILES):
                for f in EVAL_FILES:
                    inputs[f"corpus_{f.split('.')[0]}"] = corpus / f
                scene = json.loads((corpus / "meta.json").read_text())["params"]["video"]["scene"]
                inputs["corpus_scene"] = spec_path(scene)
            params = {k: v for k, v in plain.items() if k != "sources"}
            out.append(Item(id=video, params={**params, "video": video, "source": source}, inputs=inputs,
                            out_dir=ws.data(SOURCES[source]) / video, build=_build(source), reports=ws.reports("ground")))
    return out


def check(cfg: GroundConfig, ws: Workspace) -> None:
    require({"shape library": _library(ws)}, "ground", "(all)", "run the shapes stage of this profile")
    for source in cfg.sources:
        require({f"{source} PSAGs": ws.data(source)}, "ground", "(all)", "run the graph stage")


def run_item(cfg: GroundConfig, item: Item, inputs, out_dir: pathlib.Path) -> ItemResult:
    pin()   # open3d, torch and OpenCV pinned: two processes write the same bytes (psag/determinism.py)
    from psag.ground import augment, evaluate, figures, tables
    from psag.ground.pipeline import ground_psag
    from psag.ground.reference import load_psag
    from psag.ground.twin import Library

    video = item.id
    t_start = time.perf_counter()
    psag = load_psag(pathlib.Path(inputs["psag"]), video)
    lib = Library.load(pathlib.Path(inputs["shapes"]).parent)
    run = ground_psag(psag, lib, cfg)
    twin, sched, g, t_twin = run.twin, run.schedule, run.result, run.twin_seconds
    t_ground = time.perf_counter() - t_start
    names = [c.name for c in twin.scene.colliders]
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {k: out_dir / f"{k}.parquet" for k in ("nodes", "edges", "subtasks", "twists", "losses", "wrench")}
    NODES.write(augment.node_rows(psag, g, names), paths["nodes"])
    EDGES.write(augment.edge_rows(psag, g, names), paths["edges"])
    SUBTASKS.write(psag.tables["subtasks"], paths["subtasks"])
    tables.TWISTS.write(_twist_rows(g, names), paths["twists"])
    tables.LOSSES.write(g.history, paths["losses"])
    tables.WRENCH.write(_wrench_rows(g, names), paths["wrench"])
    m = {"video": video, "source": item.params["source"], "twin": twin.summary, "actuated": twin.actuated,
         "action_steps": sched.n_steps, "action_dt_s": sched.dt, "reference_twists_limited": g.limited,
         "subtasks": loss_summary(g.history)}
    reports = pathlib.Path(item.reports) if item.reports else out_dir
    tag = f"{video}_{item.build}" if item.build else video
    paths["loss_png"] = reports / f"{tag}_loss.png"
    figures.loss_curves(g.history, video, paths["loss_png"])
    twin_force = {n: np.linalg.norm(g.wrench[:, names.index(n), :3], axis=1) for n in twin.actuated}
    truth = {}
    corpus_dir = pathlib.Path(inputs["corpus_meta"]).parent if "corpus_meta" in inputs else None
    t_eval, replay_seconds = 0.0, {}
    if cfg.evaluate and corpus_dir is not None and evaluate.has_ground_truth(corpus_dir):
        t = time.perf_counter()
        m["evaluation"] = evaluation(psag, g, corpus_dir)
        truth = m["evaluation"].pop("_truth")
        replay_seconds = m["evaluation"].pop("_seconds")
        t_eval = time.perf_counter() - t
    elif cfg.evaluate:
        from psag.evaluation import SKIPPED
        m["evaluation"] = SKIPPED
    paths["force_png"] = reports / f"{tag}_force.png"
    figures.force_over_time(sched.times(), twin_force, truth, video, paths["force_png"])
    paths["metrics"] = out_dir / "metrics.json"
    write_json(paths["metrics"], m)
    facts = {"seconds": round(time.perf_counter() - t_start, 2), "seconds_twin": round(t_twin, 2),
             "seconds_grounding": round(t_ground, 2), "seconds_evaluation": round(t_eval, 2),
             "seconds_forward": g.seconds["forward"], "seconds_backward": g.seconds["backward"],
             "seconds_forces": g.seconds.get("forces", 0.0),
             **{f"seconds_replay_{k}": round(v, 2) for k, v in replay_seconds.items()}}
    return ItemResult({k: pathlib.Path(v) for k, v in paths.items()}, facts)


def loss_summary(history: list[dict]) -> list[dict]:
    """Per subtask: its terms at the reference (iteration 0) and at the kept (best) twists."""
    out = []
    for s in sorted({h["subtask"] for h in history}):
        rows = [h for h in history if h["subtask"] == s]
        best = min(rows, key=lambda h: h["total"])
        pick = lambda h: {k: round(float(h[k]), 6) for k in ("total", "C", "separation", "D", "E")}
        out.append({"subtask": s, "iterations": sum(1 for h in rows if h["grad_norm"] is not None),
                    "before": pick(rows[0]), "after": pick(best)})
    return out


def evaluation(psag, g, corpus_dir: pathlib.Path) -> dict:
    from psag.ground import evaluate as ev
    from psag.ground.augment import pose_at_time
    from psag.ground.actions import reference_poses
    from psag.corpus.io import WRENCH
    from psag.ground.reference import interp_pose

    tools = ev.match_tools(psag, g, corpus_dir)
    forces = ev.force_metrics(psag, g, corpus_dir, tools)
    A = ev.alignment(psag, corpus_dir)
    start = ev.corpus_start_poses(corpus_dir, tools)
    names = [c.name for c in g.twin.scene.colliders]
    t0 = g.schedule.t0
    opt = ev.targets_from(lambda n, t: pose_at_time(g, names.index(n), t), tools, t0, A, start)
    times = g.schedule.times()
    refs = {n: reference_poses(psag, n, times, g.twin.smoothing) for n in tools.values()}
    ref_at = lambda n, t: interp_pose(times, refs[n], t)
    ref = ev.targets_from(ref_at, tools, t0, A, start)
    rows = WRENCH.read(corpus_dir / "wrench.parquet").to_pylist()
    truth = {c: (np.array([r["time"] for r in rows if r["collider"] == c]),
                 np.array([np.linalg.norm(r["force"]) for r in rows if r["collider"] == c])) for c in tools}
    out, seconds = {"tools": tools, "alignment": A.round(5).tolist(), "force": forces}, {}
    for name, targets in (("optimized", opt), ("reference", ref)):
        t = time.perf_counter()
        out[f"replay_{name}"] = ev.replay(corpus_dir, targets)
        seconds[name] = time.perf_counter() - t
    return {**out, "_truth": truth, "_seconds": seconds}


def _twist_rows(g, names) -> list[dict]:
    times = g.schedule.times()
    rows = []
    for k in range(g.schedule.n_steps):
        for j, n in enumerate(g.twin.actuated):
            ci = names.index(n)
            rows.append(dict(step=k, t_start=float(times[k]), t_end=float(times[k + 1]),
                             subtask=int(g.schedule.subtask_of_step[k]), node=n,
                             twist_reference=g.reference_twists[k, j].tolist(), twist=g.twists[k, j].tolist(),
                             pos_world=g.poses[k + 1, ci, :3].tolist(), quat_world=g.poses[k + 1, ci, 3:].tolist()))
    return rows


def _wrench_rows(g, names) -> list[dict]:
    times = g.schedule.times()
    kin = {c.name: c.kinematic for c in g.twin.scene.colliders}
    return [dict(step=k, t_start=float(times[k]), t_end=float(times[k + 1]), collider=n, kinematic=kin[n],
                 force=g.wrench[k, ci, :3].tolist(), torque=g.wrench[k, ci, 3:].tolist(), work=float(g.work[k, ci]),
                 origin=g.poses[k + 1, ci, :3].tolist())
            for k in range(g.schedule.n_steps) for ci, n in enumerate(names)]


def summarize(cfg: GroundConfig, ws: Workspace, results) -> dict:
    from psag.ground.metrics import summary
    # dvc.yaml names every source's folder as an output and DVC refuses a missing one: a source that is
    # not configured (default: graph only) leaves its folder there, empty
    for folder in SOURCES.values():
        ws.data(folder).mkdir(parents=True, exist_ok=True)
    return summary(results)


STAGE = Stage(name="ground", config=GroundConfig, entry="psag.ground.stage", items=items, run_item=run_item,
              summarize=summarize, check=check)
