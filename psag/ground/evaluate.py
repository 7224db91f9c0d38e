"""Evaluation only (reads the corpus's ground truth): the recovered tool force against the recorded
wrench, and held-out physics: the grounded trajectory replayed in the corpus's own scene.

- Force: the magnitude of the twin's force of the material on the tool per action step (its mean
  over the step) against that of the corpus's force on the matched collider, averaged as a vector
  over the same span (magnitudes, so the frames of the two worlds need not agree): RMSE (N), peak
  error (% of the true peak), Pearson correlation.
- Replay: the corpus scene of the video is rebuilt (true geometry, materials and simulation
  settings from its meta.json) and each of its scripted colliders matched to an actuated node is
  driven as the corpus drives it (one twist per frame towards a target), its target being its true
  first pose moved by the node's world displacement since the twin's first frame, A D(t) A^-1 C(0)
  with D the displacement and A the yaw-and-shift map from the PSAG's world onto the corpus's,
  fitted on the nodes both name alike at frame 0. Colliders without a matched node hold still.
  The corpus's success check is applied, for the optimized and for the reference trajectory.
"""
from __future__ import annotations

import json
import pathlib

import numpy as np

from psag.ground.optimize import Grounding
from psag.ground.reference import Psag, pose_matrix


def has_ground_truth(corpus_dir: pathlib.Path) -> bool:
    return (corpus_dir / "meta.json").is_file() and (corpus_dir / "wrench.parquet").is_file() \
        and (corpus_dir / "nodes.parquet").is_file()


def _gt_nodes(corpus_dir: pathlib.Path) -> list[dict]:
    from psag.contracts import NODES
    return NODES.read(corpus_dir / "nodes.parquet").to_pylist()


def _base(name: str) -> str:
    from psag.graph.points import base_name
    return base_name(name.split(".")[0])


def match_tools(psag: Psag, g: Grounding, corpus_dir: pathlib.Path) -> dict[str, str]:
    """Corpus collider -> actuated node: a hand for a hand; for a tool, an actuated rigid node whose
    name, label or retrieved category is its kind (retrieval may call the knife node a slicer); the
    nearest at frame 0 (the PSAG's world aligned onto the corpus's). No match: not compared."""
    meta = json.loads((corpus_dir / "meta.json").read_text())
    from psag.corpus.scene import load_spec

    spec = load_spec(meta["params"]["video"]["scene"], meta["video"])
    first = {r["node"]: np.asarray(r["pos_world"]) for r in _gt_nodes(corpus_dir) if r["frame"] == 0}
    A = alignment(psag, corpus_dir)             # the PSAG's world onto the corpus's
    out = {}
    for o in spec.objects:
        if o.physics != "tool":
            continue
        cands = [n for n in g.twin.actuated if psag.tracks[n].is_hand] if o.kind == "hand" else \
            [n for n in g.twin.actuated if not psag.tracks[n].is_hand
             and o.kind in (_base(n), psag.tracks[n].label, psag.tracks[n].category)]
        if cands and o.name in first:
            d = [np.linalg.norm((A @ psag.tracks[n].pose_at(g.schedule.t0))[:3, 3] - first[o.name]) for n in cands]
            out[o.name] = cands[int(np.argmin(d))]
    return out


def alignment(psag: Psag, corpus_dir: pathlib.Path) -> np.ndarray:
    """Yaw about z and a shift taking the PSAG's world onto the corpus's, from the nodes of frame 0
    whose base names (or categories) agree; identity when fewer than two agree."""
    gt = {r["node"]: np.asarray(r["pos_world"]) for r in _gt_nodes(corpus_dir) if r["frame"] == 0}
    gt_by_base: dict[str, list[str]] = {}
    for n in gt:
        gt_by_base.setdefault(_base(n), []).append(n)
    P, Q = [], []
    for n, t in psag.tracks.items():
        if t.parent or t.frames[0] != 0:
            continue
        keys = [k for k in (n, _base(n), t.category) if k]
        match = next((gt_by_base[k][0] for k in keys if k in gt_by_base and len(gt_by_base[k]) == 1), None)
        if match is not None and not t.is_hand:
            P.append(t.T[0, :3, 3])
            Q.append(gt[match])
    A = np.eye(4)
    if len(P) < 2:
        return A
    P, Q = np.asarray(P), np.asarray(Q)
    pc, qc = P.mean(0), Q.mean(0)
    H = (P - pc)[:, :2].T @ (Q - qc)[:, :2]
    U, _, Vt = np.linalg.svd(H)
    R2 = Vt.T @ U.T
    if np.linalg.det(R2) < 0:
        Vt[-1] *= -1
        R2 = Vt.T @ U.T
    A[:2, :2] = R2
    A[:3, 3] = qc - A[:3, :3] @ pc
    return A


def force_metrics(psag: Psag, g: Grounding, corpus_dir: pathlib.Path, tools: dict[str, str]) -> dict:
    from psag.corpus.io import WRENCH

    rows = WRENCH.read(corpus_dir / "wrench.parquet").to_pylist()
    times = g.schedule.times()
    names = g.twin.scene.colliders
    col_names = [c.name for c in names]
    out = {}
    for corpus_name, node in tools.items():
        gt = sorted((r for r in rows if r["collider"] == corpus_name), key=lambda r: r["frame"])
        t_gt = np.array([r["time"] for r in gt])
        f_gt = np.array([r["force"] for r in gt], float).reshape(-1, 3)
        est, true = [], []
        for k in range(g.schedule.n_steps):
            # a corpus frame's wrench is the average over the sim step that ends at it; the twin's is
            # the average force vector over its action step, so the truth is the magnitude of the
            # mean vector over the frames of that step (not the mean magnitude: a sawing knife's
            # force turns from frame to frame, and its mean magnitude was up to 40 % larger)
            sel = (t_gt > times[k] + 1e-9) & (t_gt <= times[k + 1] + 1e-9)
            if sel.any():
                est.append(float(np.linalg.norm(g.wrench[k, col_names.index(node), :3])))
                true.append(float(np.linalg.norm(f_gt[sel].mean(0))))
        est, true = np.asarray(est), np.asarray(true)
        m = {"node": node, "steps": len(est), "twin_force_N": est.round(4).tolist(), "true_force_N": true.round(4).tolist()}
        if len(est) >= 2:
            peak_true = float(true.max())
            m["rmse_N"] = float(np.sqrt(np.mean((est - true) ** 2)))
            m["peak_true_N"], m["peak_twin_N"] = peak_true, float(est.max())
            m["peak_error_pct"] = 100.0 * abs(est.max() - peak_true) / peak_true if peak_true > 0 else None
            m["correlation"] = float(np.corrcoef(est, true)[0, 1]) if est.std() > 0 and true.std() > 0 else None
        out[corpus_name] = m
    return out


def replay(corpus_dir: pathlib.Path, targets, progress: bool = False) -> dict:
    """Run the corpus scene with its colliders driven towards targets[name](t) (4x4, world) and apply
    its success check; a collider missing from `targets` holds still."""
    import psag.sim as sim
    from psag.corpus import groundtruth as G
    from psag.corpus.config import CorpusConfig, GroundTruthConfig, RenderConfig, SimulationConfig, VideoConfig
    from psag.corpus.scene import load_spec
    from psag.corpus.scripts import twist_towards
    from psag.corpus.success import evaluate as success
    from psag.corpus.world import build_world

    meta = json.loads((corpus_dir / "meta.json").read_text())
    p, video = meta["params"], meta["video"]
    cfg = CorpusConfig(videos={video: VideoConfig(**p["video"])}, render=RenderConfig(**p["render"]),
                       sim=SimulationConfig(**p["sim"]), gt=GroundTruthConfig(**p["gt"]))
    spec = load_spec(p["video"]["scene"], video)
    world = build_world(spec, cfg, int(p["video"]["seed"]), video)
    s = sim.Simulator(world.sim_scene, device=cfg.sim.device)
    fps, n_frames = float(meta["fps"]), int(meta["frames"])
    step_dt = world.sim_scene.config.step_duration
    start = {n: pose_matrix(*s.tool_pose(n)) for n in s.tool_names}
    labels = {i: n for n, i in world.instance_ids.items()}

    def new_id(name):
        i = max(labels) + 1
        labels[i] = name
        return i

    trackers = {b: G.PieceTracker(b, world.instance_ids[b], new_id, cfg.gt.link_cells * world.spacing,
                                  cfg.gt.piece_min_fraction) for b in world.bodies}
    avoid = spec.success.get("avoid")
    samples = None
    if avoid:
        mesh = world.geometry[avoid["tool"]].mesh
        samples = G.surface_samples(mesh, cfg.gt.surface_samples, int(p["video"]["seed"]))
    first, avoid_min = s.state(), None
    diverged = None
    for f in range(n_frames):
        if f > 0:
            t = f / fps
            for k in range(cfg.sim.steps_per_frame):
                tk = (f - 1) / fps + (k + 1) * step_dt
                tw = np.stack([twist_towards(pose_matrix(*s.tool_pose(n)), targets[n](tk) if n in targets else start[n],
                                             step_dt) for n in s.tool_names])
                try:
                    s.step(tw)
                except sim.SimulationDiverged as exc:
                    diverged = str(exc)
                    break
            if diverged:
                break
        state = s.state()
        for tr in trackers.values():
            tr.update(state)
        if avoid:
            T = pose_matrix(*s.tool_pose(avoid["tool"]))
            pts = samples @ T[:3, :3].T + T[:3, 3]
            d = float(sim.observables.signed_distance(s, avoid["obstacle"], pts).min())
            avoid_min = d if avoid_min is None else min(avoid_min, d)
    if diverged:
        return {"success": False, "diverged": diverged}
    return success(spec, s, first, {b: len(tr.pieces) for b, tr in trackers.items()}, avoid_min, video)


def targets_from(poses_at, nodes: dict[str, str], t0: float, A: np.ndarray, start: dict[str, np.ndarray]):
    """Corpus collider -> t -> target pose: its true first pose moved by its node's displacement."""
    Ainv = np.linalg.inv(A)
    out = {}
    for corpus_name, node in nodes.items():
        N0inv = np.linalg.inv(poses_at(node, t0))
        C0 = start[corpus_name]
        out[corpus_name] = (lambda t, node=node, N0inv=N0inv, C0=C0: A @ poses_at(node, t) @ N0inv @ Ainv @ C0)
    return out


def corpus_start_poses(corpus_dir: pathlib.Path, names) -> dict[str, np.ndarray]:
    """True first pose of the corpus's scripted colliders (from its scene spec)."""
    from psag.corpus.scene import load_spec

    meta = json.loads((corpus_dir / "meta.json").read_text())
    spec = load_spec(meta["params"]["video"]["scene"], meta["video"])
    return {n: spec.object(n).pose for n in names}
