"""The PSAG of one video from its per-object point clouds: nodes, edges, subtasks (pure, no I/O).

Documented edge cases: a video with no hand among its objects is a GraphError (the hand is the only
given root); a video where the hand touches nothing is a valid graph of the hand nodes alone, with
no edges and a single `start` subtask spanning the video.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree
from tqdm import tqdm

from psag.determinism import pin
from psag.geometry import quat
from psag.graph.config import GraphConfig
from psag.graph.contacts import PairContact, frame_contacts, pixel_footprint
from psag.graph.errors import GraphError
from psag.graph.fit import fit_clip, principal_pose, scaling, upright_pose
from psag.graph.hierarchy import Hierarchy, build_hierarchy, cloud_motion, is_dynamic, persistent_frames, scene_jitter
from psag.graph.points import Observation, base_name
from psag.graph.subtasks import Subtask, split_subtasks
from psag.shapes.library import DEFORMABLE


FIT_POINTS = 600      # ICP sees at most this many observed points (evenly spread): enough for a pose
NODE_POINTS = 256     # a deformable node keeps at most this many of its points per frame
SEEN_QUANTILE = 0.8   # rigid shapes are sized to this quantile of the per-frame extents (occlusion shrinks, noise grows them)


def _thin(points: np.ndarray, n: int) -> np.ndarray:
    return points if len(points) <= n else points[np.linspace(0, len(points) - 1, n).astype(int)]


def is_hand(name: str) -> bool:
    n = name.lower()
    return n == "hand" or n.endswith("_hand") or n.startswith("hand_") or n.startswith("hand.")


@dataclass
class NodeState:
    frame: int
    T: np.ndarray                 # world from node frame
    scale: np.ndarray             # extents along the node's axes
    lo: np.ndarray                # box lower corner in the node frame
    n_points: int
    points: np.ndarray | None = None   # deformables: the node's points (world, thinned), what a twin is built from


@dataclass
class Graph:
    video: str
    times: np.ndarray
    hierarchy: Hierarchy
    labels: dict[str, str]
    parents: dict[str, str]
    states: dict[str, dict[int, NodeState]]
    contacts: dict[int, list[PairContact]]
    splits: dict[int, list[tuple[str, str]]]
    subtasks: list[Subtask]
    retrieval: dict[str, dict] = field(default_factory=dict)
    residuals: dict[str, list[float]] = field(default_factory=dict)
    models: dict[str, np.ndarray] = field(default_factory=dict)   # rigid nodes: fitted shape, node frame


def base_label(name: str) -> str:
    """The label behind a node id: 'cucumber.2' (a ground-truth piece) and 'pizza_8' (a track) name their body's label."""
    return base_name(name.split(".")[0])


def link_pieces(obs: Observation, voxel: float) -> tuple[dict[str, str], dict[int, list[tuple[str, str]]]]:
    """Parent of every object first seen after frame 0 whose points lie where an object of the same label was a
    frame earlier (the label check keeps water that comes into view out of its carton from being a piece of it)."""
    parents, splits, seen = {}, {}, set(obs.clouds[0]) if obs.clouds else set()
    for t in range(1, obs.n_frames):
        for name in sorted(set(obs.clouds[t]) - seen):
            pts, best, best_f = obs.clouds[t][name], None, 0.5
            for other, prev in obs.clouds[t - 1].items():
                if base_label(other) != base_label(name):
                    continue
                f = float(np.mean(cKDTree(prev).query(pts)[0] <= 2.5 * voxel))
                if f > best_f:
                    best, best_f = other, f
            if best is not None:
                parents[name] = best
                splits.setdefault(t, []).append((best, name))
        seen |= set(obs.clouds[t])
    return parents, splits


def root_of(name: str, parents: dict[str, str]) -> str:
    while name in parents:
        name = parents[name]
    return name


@dataclass
class Interactions:
    parents: dict[str, str]                      # piece -> the body it was cut from
    splits: dict[int, list[tuple[str, str]]]
    contacts: dict[int, list[PairContact]]
    hierarchy: Hierarchy


def interactions(obs: Observation, cfg: GraphConfig, progress: bool = True) -> Interactions:
    """Pieces, per-frame contacts, and the hierarchy (levels, roles) of the objects seen."""
    names = sorted({n for c in obs.clouds for n in c})
    hands = [n for n in names if is_hand(n)]
    if not hands:
        raise GraphError(f"video {obs.video!r}: no hand among the objects seen ({', '.join(names) or 'none'}); "
                         "the hand is the root of every interaction")
    parents, splits = link_pieces(obs, cfg.voxel_m)
    contacts, contact_frames = {}, {}
    for t, clouds in enumerate(tqdm(obs.clouds, desc=f"graph {obs.video}: contacts", disable=not progress)):
        fp = None
        if cfg.contact_threshold_px > 0:
            centre, fx = obs.world_from_camera[t][:3, 3], obs.K[t][0, 0]
            fp = {n: pixel_footprint(p, centre, fx) for n, p in clouds.items()}
        cs = frame_contacts(clouds, cfg.contact_threshold_m, cfg.region_sigma_m, cfg.region_cutoff, cfg.voxel_m,
                            footprint=fp, threshold_px=cfg.contact_threshold_px)
        contacts[t] = cs
        for c in cs:
            if c.contact:
                contact_frames.setdefault(frozenset((c.src, c.dst)), set()).add(t)
    # dynamic objects pass interaction on: those whose points move or deform beyond their own jitter,
    # and bodies that split; only contacts lasting a few frames carry interaction
    tracks = {n: [c[n] for c in obs.clouds if n in c] for n in names}
    floor = scene_jitter(list(tracks.values()))
    moved = {n: cloud_motion(tracks[n]) for n in names}
    dynamic = {n for n in names if is_dynamic(tracks[n], cfg.motion_threshold_m, cfg.motion_noise_factor, floor, moved[n])}
    if obs.anchored:    # the support the world is anchored on is still by construction: its jitter is the depth's
        dynamic -= {n for n in names if base_name(n) == cfg.support_label}
    dynamic |= set(parents) | set(parents.values())
    # persistence is judged per pair of bodies: a contact with the cucumber that goes on with its pieces lasts
    body = lambda n: root_of(n, parents)
    by_body: dict[frozenset, set[int]] = {}
    for p, f in contact_frames.items():
        by_body.setdefault(frozenset(body(n) for n in p), set()).update(f)
    runs = {q: persistent_frames(f, cfg.contact_min_frames, cfg.contact_gap_frames) for q, f in by_body.items()}
    lasting = {p: f & runs[frozenset(body(n) for n in p)] for p, f in contact_frames.items()}
    lasting = {p: f for p, f in lasting.items() if f}
    # material (a detected deformable category) that a moving body presses on and moves over is deformed
    # by it, seen or not: the rolled dough, half hidden under its pin, passes interaction on to its board
    movers = dynamic | set(hands)
    for p, f in sorted(lasting.items(), key=lambda kv: sorted(kv[0])):
        a, b = sorted(p)
        for m, other in ((a, b), (b, a)):
            if obs.category(m) in DEFORMABLE and other in movers and \
                    cloud_motion([obs.clouds[t][other] for t in sorted(f)]) > cfg.motion_threshold_m:
                dynamic.add(m)
    support = next((n for n in names if base_name(n) == cfg.support_label), None) if cfg.support_label else None
    hier = build_hierarchy(names, hands, lasting, dynamic, cfg.levels, {c: root_of(c, parents) for c in parents},
                           moved, support, {n for n in names if obs.category(n) in DEFORMABLE})
    for child, parent in sorted(parents.items()):       # pieces of a kept object are kept, as their parent
        root = root_of(child, parents)
        if root in hier.levels and child not in hier.levels:
            hier.levels[child] = hier.levels[root]
        if root in hier.levels:
            hier.roles[child] = hier.roles.get(root, "other")
    hier.dropped = sorted(set(names) - set(hier.levels))
    return Interactions(parents, splits, contacts, hier)


def touching(obs: Observation, contacts: dict[int, list[PairContact]], name: str, which) -> dict[int, np.ndarray]:
    """frame -> the points of the objects `which` accepts that are in contact with `name` in that frame
    (frames without one left out)."""
    out = {}
    for t, cs in contacts.items():
        others = [c.dst if c.src == name else c.src for c in cs if c.contact and name in (c.src, c.dst)]
        others = [o for o in others if which(o) and o in obs.clouds[t]]
        if others:
            out[t] = np.vstack([obs.clouds[t][o] for o in others])
    return out


def build_graph(obs: Observation, cfg: GraphConfig, retriever, progress: bool = True) -> Graph:
    pin()  # open3d's ICP sums on TBB threads in a varying order: one thread, same bits every run
    ia = interactions(obs, cfg, progress)
    parents, splits, contacts, hier = ia.parents, ia.splits, ia.contacts, ia.hierarchy
    kept = set(hier.levels)

    labels, retrieval, shapes = {}, {}, {}
    for n in sorted(kept):
        if is_hand(n):
            labels[n] = "hand"
            continue
        root = root_of(n, parents)
        if root not in retrieval:
            frames = sorted((t for t, c in enumerate(obs.clouds) if root in c), key=lambda t: -len(obs.clouds[t][root]))
            clouds = [obs.clouds[t][root] for t in frames[:cfg.retrieval_frames]] or \
                     [obs.clouds[t][n] for t in range(obs.n_frames) if n in obs.clouds[t]][:cfg.retrieval_frames]
            # the category is the detector's, the shape retrieval's (over the whole library for a label it lacks)
            detected = obs.category(root)
            r = retriever.retrieve(clouds, detected)
            retrieval[root] = {"category": r.category, "library_index": r.index, "similarity": round(r.similarity, 4),
                               "deformable": r.deformable, "detected": detected,
                               "searched": "detected category" if r.restricted else "whole library"}
            shapes[root] = r
        labels[n] = retrieval[root]["category"]
        retrieval.setdefault(n, retrieval[root])

    states: dict[str, dict[int, NodeState]] = {n: {} for n in kept}
    residuals: dict[str, list[float]] = {}
    models: dict[str, np.ndarray] = {}
    up = np.array([0.0, 0.0, 1.0]) if obs.z_up else None     # the upright tie-break needs the world's up
    for n in tqdm(sorted(kept), desc=f"graph {obs.video}: poses", disable=not progress):
        frames = [t for t in range(obs.n_frames) if n in obs.clouds[t]]
        r = shapes.get(root_of(n, parents))
        support = up is not None and obs.category(n) == cfg.support_label   # its plane is the world's z = 0
        rigid = r is not None and not r.deformable and n not in parents and not support
        if rigid:
            # the largest extents seen, robustly: a high quantile over frames, not one noisy frame's max
            seen = np.quantile([principal_pose(obs.clouds[t][n])[2] for t in frames], SEEN_QUANTILE, axis=0)
            scale = scaling(r.points, seen)
            model = scale(r.points)
            models[n] = model
            # anchors (psag.graph.fit): its handle is where the hands touch it, a tool's working point
            # (its category origin) where it touches the object it acts on
            anchors = []
            if r.grasp is not None:
                anchors.append((scale(r.grasp[None])[0], touching(obs, contacts, n, is_hand)))
            if hier.roles.get(n) == "tool":
                objects = {m for m, role in hier.roles.items() if role == "object"}
                anchors.append((scale(np.zeros((1, 3)))[0], touching(obs, contacts, n, objects.__contains__)))
            fits = fit_clip({t: _thin(obs.clouds[t][n], FIT_POINTS) for t in frames}, model,
                            cfg.icp_max_distance_m, cfg.icp_iterations, up=up,
                            times={t: float(obs.times[t]) for t in frames}, anchors=anchors)
            lo, hi = model.min(0), model.max(0)
            for t in frames:
                states[n][t] = NodeState(t, fits[t].T, hi - lo, lo, len(obs.clouds[t][n]))
                residuals.setdefault(n, []).append(fits[t].residual)
        else:
            axes = None
            for t in frames:
                c, axes, ext, lo = upright_pose(obs.clouds[t][n], up, axes) if support else \
                    principal_pose(obs.clouds[t][n], axes)
                T = np.eye(4)
                T[:3, :3], T[:3, 3] = axes, c
                states[n][t] = NodeState(t, T, ext, lo, len(obs.clouds[t][n]),
                                         _thin(obs.clouds[t][n], NODE_POINTS).astype(np.float32))

    kept_contacts = {t: [c for c in cs if c.src in kept and c.dst in kept] for t, cs in contacts.items()}
    sets = [frozenset(frozenset((c.src, c.dst)) for c in kept_contacts[t] if c.contact) for t in range(obs.n_frames)]
    kept_splits = {t: [(p, c) for p, c in v if c in kept] for t, v in splits.items()}
    kept_splits = {t: v for t, v in kept_splits.items() if v}
    subtasks = split_subtasks(sets, kept_splits, cfg.min_subtask_frames)
    return Graph(obs.video, obs.times, hier, labels, {c: p for c, p in parents.items() if c in kept}, states,
                 kept_contacts, kept_splits, subtasks, retrieval, residuals, models)


def node_quat(T: np.ndarray) -> list[float]:
    return quat(T[:3, :3]).tolist()
