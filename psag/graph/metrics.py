"""The graph against the corpus's ground truth (nodes.parquet, edges.parquet, meta.json, scene geometry).

- node position error (m) and orientation error (deg), raw (the geodesic angle) and symmetry-aware
  (to the nearest copy of the true orientation under the true shape's symmetries, psag.graph.symmetry:
  a cylinder's turns about its axis, a box's half-turns; a piece, whose true shape is not built here,
  under the four axis-sign choices an oriented box cannot tell apart), and the angle of the first
  axis (sign-free), per node over the frames both see it (hands excluded: their true frame is the
  grasp frame, not a box);
- retrieval category accuracy and the Chamfer distance (m) of each fitted rigid shape to the true
  one, both posed, at the frame with the most points;
- contact precision / recall per frame over the pairs of the ground truth's interacting objects
  (roles hand, tool, object, receptacle, and their pieces); mean over frames where defined;
- subtask boundary error (frames): the same splitting rule on the true contacts, mean distance of
  each true boundary to the nearest estimated one;
- fraction of distractors kept: objects of role `other` in the corpus's evaluation roles that the
  graph keeps, the support excepted (the table, role `support`: what grounding stands the scene on);
- the role table: per role (hand, tool, object, receptacle) the true objects of the nodes given it
  (pieces as their body) against the corpus's evaluation roles; `roles_correct` when all four match.
With perceived input (source `depth`) the estimate lives in its own world under track names: for
evaluation only, it is mapped to the corpus world and each node is named after the true object
whose mask covers most of its pixels. An anchored estimate (z-up, table at z = 0, as the corpus)
is mapped by the turn about z and the shift in the table plane that put its camera 0 where the true
one is (seen from above: position and heading), so its height and tilt are measured too; an
unanchored one (camera 0's frame) by the true pose of camera 0.
"""
from __future__ import annotations

import pathlib

import numpy as np

from psag.contracts import EDGES, NODES, read_json
from psag.geometry import pose_matrix
from psag.graph.build import Graph
from psag.graph.fit import SIGN_FLIPS
from psag.graph.subtasks import boundary_error, split_subtasks
from psag.graph.symmetry import NONE, Symmetry, symmetric_angle_deg, symmetries
from psag.shapes.library import chamfer, sample_surface


BOX_SIGNS = Symmetry(tuple(SIGN_FLIPS))    # what an oriented box leaves undefined


def angle_deg(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """The smallest angle over the four axis-sign choices of an oriented box."""
    return symmetric_angle_deg(Ra, Rb, BOX_SIGNS)


def _root(name: str) -> str:
    return name.split(".")[0]


def true_surfaces(meta: dict, n: int = 1024, seed: int = 0) -> dict[str, np.ndarray]:
    from psag.corpus.scene import build_objects, load_spec
    p = meta["params"]["video"]
    spec = load_spec(p["scene"], meta["video"])
    return {k: sample_surface(g.mesh, n, seed)[0] for k, g in build_objects(spec, p["seed"]).items()}


def true_symmetries(meta: dict) -> dict[str, Symmetry]:
    """The rotational symmetries of each true object's shape (two samplings of its mesh)."""
    a, b = true_surfaces(meta, 3000, 1), true_surfaces(meta, 3000, 2)
    return {k: symmetries(a[k], b[k]) for k in a}


def plane_alignment(W_est: np.ndarray, W_true: np.ndarray) -> np.ndarray:
    """The turn about z and shift in xy taking camera pose W_est's position and heading (its optical axis
    seen from above) onto W_true's, both in z-up worlds sharing the plane z = 0."""
    heading = lambda W: np.arctan2(W[1, 2], W[0, 2])
    a = heading(W_true) - heading(W_est)
    A = np.eye(4)
    A[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    A[:2, 3] = W_true[:2, 3] - A[:2, :2] @ W_est[:2, 3]
    return A


def gt_alignment(obs, video) -> tuple[np.ndarray, dict[str, str]]:
    """For perceived input: the map from its world (camera 0) to the corpus world, and node -> true object
    (the true instance covering most of the node's pixels over the video). Evaluation only: `video`
    is a psag.corpus.reader.CorpusVideo, read through its ground-truth accessor."""
    gt = video.ground_truth()
    W_gt = np.asarray(gt.array("world_from_camera")[0], float)
    align = plane_alignment(obs.world_from_camera[0], W_gt) if getattr(obs, "anchored", False) \
        else W_gt @ np.linalg.inv(obs.world_from_camera[0])
    gt_inst = gt.array("instance")
    gt_names = gt.labels()
    names = {}
    for mid, name in obs.names.items():
        sel = obs.instance == mid
        if sel.any() and gt_inst.shape == obs.instance.shape:
            ids, counts = np.unique(gt_inst[sel], return_counts=True)
            keep = ids != 0
            if keep.any():
                names[name] = gt_names.get(int(ids[keep][np.argmax(counts[keep])]), name)
    return align, names


def _aligned(g: Graph, nodes: list[dict], edges: list[dict], align: np.ndarray, rename: dict[str, str]):
    """The estimate in the corpus world with true object names (identity for ground-truth input)."""
    from psag.geometry import pose_of
    rn = lambda n: rename.get(n, n)
    for r in nodes:
        p, q = pose_of(align @ pose_matrix(r["pos_world"], r["quat_world"]))
        r.update(node=rn(r["node"]), pos_world=p.tolist(), quat_world=q.tolist())
    for e in edges:
        e.update(src=rn(e["src"]), dst=rn(e["dst"]))
    return nodes, edges


def true_contacts(g: Graph, video, rename: dict[str, str] | None) -> dict[frozenset, set[int]]:
    """The frames of each true contact between two nodes of the graph (for the contact timeline)."""
    truth: dict[frozenset, set[int]] = {}
    back = {v: k for k, v in (rename or {}).items()}
    for e in video.ground_truth().edges():
        src, dst = back.get(e["src"], e["src"]), back.get(e["dst"], e["dst"])
        if e["relation"] == "contact" and e["contact"] and src in g.states and dst in g.states:
            truth.setdefault(frozenset((src, dst)), set()).add(e["frame"])
    return truth


def evaluate(g: Graph, pred_nodes: pathlib.Path, pred_edges: pathlib.Path, corpus_dir: pathlib.Path,
             min_subtask_frames: int, align: np.ndarray | None = None, rename: dict[str, str] | None = None) -> dict:
    meta = read_json(corpus_dir / "meta.json")
    gt_nodes = NODES.read(corpus_dir / "nodes.parquet").to_pylist()
    gt_edges = EDGES.read(corpus_dir / "edges.parquet").to_pylist()
    nodes, edges = NODES.read(pred_nodes).to_pylist(), EDGES.read(pred_edges).to_pylist()
    align = np.eye(4) if align is None else align
    rename = rename or {}
    nodes, edges = _aligned(g, nodes, edges, align, rename)
    rn = lambda n: rename.get(n, n)
    n_frames = len(g.times)
    gt = {(r["frame"], r["node"]): r for r in gt_nodes}
    labels = {r["node"]: r["label"] for r in gt_nodes}

    meta_ok = "params" in meta
    surfaces = true_surfaces(meta) if meta_ok else {}   # scene geometry of the corpus
    sym = true_symmetries(meta) if meta_ok else {}
    pos, ang, raw, axis, per_node = [], [], [], [], {}
    for r in nodes:
        t = gt.get((r["frame"], r["node"]))
        if t is None or r["role"] == "hand":
            continue
        dp = float(np.linalg.norm(np.subtract(r["pos_world"], t["pos_world"])))
        Ra, Rb = pose_matrix(r["pos_world"], r["quat_world"])[:3, :3], pose_matrix(t["pos_world"], t["quat_world"])[:3, :3]
        da = symmetric_angle_deg(Ra, Rb, sym.get(r["node"], BOX_SIGNS))
        dr = symmetric_angle_deg(Ra, Rb, NONE)
        dx = float(np.degrees(np.arccos(np.clip(abs(Ra[:, 0] @ Rb[:, 0]), 0, 1))))
        pos.append(dp), ang.append(da), raw.append(dr), axis.append(dx)
        e = per_node.setdefault(r["node"], {"pos": [], "ang": [], "raw": [], "axis": []})
        e["pos"].append(dp), e["ang"].append(da), e["raw"].append(dr), e["axis"].append(dx)

    cats = {rn(n): v["category"] for n, v in g.retrieval.items() if rn(n) in labels and "." not in rn(n)}
    fit_chamfer = {}
    for n, model in g.models.items():
        true = rn(n)
        if true not in surfaces or not g.states[n]:
            continue
        t = max(g.states[n], key=lambda f: g.states[n][f].n_points)
        if (t, true) not in gt:
            continue
        T, Tg = align @ g.states[n][t].T, pose_matrix(gt[(t, true)]["pos_world"], gt[(t, true)]["quat_world"])
        fit_chamfer[true] = round(chamfer(model @ T[:3, :3].T + T[:3, 3], surfaces[true] @ Tg[:3, :3].T + Tg[:3, 3]), 5)

    roles = meta.get("roles_for_evaluation_only", {})
    universe = {n for role, ns in roles.items() if role != "other" for n in ns}
    inside = lambda a, b: _root(a) in universe and _root(b) in universe
    truth = [set() for _ in range(n_frames)]
    for e in gt_edges:
        if e["relation"] == "contact" and e["contact"] and inside(e["src"], e["dst"]) and e["frame"] < n_frames:
            truth[e["frame"]].add(frozenset((e["src"], e["dst"])))
    est = [set() for _ in range(n_frames)]
    for e in edges:
        if e["relation"] == "contact" and e["contact"] and inside(e["src"], e["dst"]):
            est[e["frame"]].add(frozenset((e["src"], e["dst"])))
    prec = [len(est[t] & truth[t]) / len(est[t]) for t in range(n_frames) if est[t]]
    rec = [len(est[t] & truth[t]) / len(truth[t]) for t in range(n_frames) if truth[t]]
    gt_splits = {}
    for e in gt_edges:
        if e["relation"] == "split":
            gt_splits.setdefault(e["frame"], []).append((e["src"], e["dst"]))
    true_b = [s.start for s in split_subtasks([frozenset(s) for s in truth], gt_splits, min_subtask_frames)][1:]
    est_b = [s.start for s in g.subtasks][1:]
    b_err = boundary_error(est_b, true_b)

    seen = {rn(n) for n in set(g.states) | set(g.hierarchy.dropped)}
    kept_true = {rn(n) for n in g.hierarchy.levels}
    distractors = [n for n in roles.get("other", []) if n in seen]
    support = {rn(n) for n, r in g.hierarchy.roles.items() if r == "support"}
    kept_d = [n for n in distractors if n in kept_true - support]
    role_table = {r: {"estimated": sorted({_root(rn(n)) for n, x in g.hierarchy.roles.items() if x == r}),
                      "true": sorted(roles.get(r, []))} for r in ("hand", "tool", "object", "receptacle")}
    mean = lambda v: round(float(np.mean(v)), 5) if v else None
    return {
        "nodes": len(g.states), "frames": n_frames,
        "position_error_m": mean(pos), "orientation_error_deg": mean(ang), "orientation_error_raw_deg": mean(raw),
        "first_axis_error_deg": mean(axis),
        "per_node": {n: {"position_error_m": mean(v["pos"]), "orientation_error_deg": mean(v["ang"]),
                         "orientation_error_raw_deg": mean(v["raw"]), "first_axis_error_deg": mean(v["axis"]),
                         "symmetry": sym[n].kind if n in sym else "box signs"}
                     for n, v in sorted(per_node.items())},
        "category_accuracy": mean([float(c == labels[n]) for n, c in cats.items()]),
        "categories": {n: {"retrieved": c, "true": labels[n]} for n, c in sorted(cats.items())},
        "fitted_chamfer_m": fit_chamfer,
        "contact_precision": mean(prec), "contact_recall": mean(rec),
        "subtask_boundaries": {"estimated": est_b, "true": true_b,
                               "error_frames": (round(b_err, 3) if b_err is not None and np.isfinite(b_err) else None)},
        "distractors_kept_fraction": round(len(kept_d) / len(distractors), 4) if distractors else 0.0,
        "distractors": {"seen": distractors, "kept": kept_d, "support": sorted(support)},
        "roles_correct": all(v["estimated"] == v["true"] for v in role_table.values()) if roles else None,
        "roles": role_table,
        "kept": {n: {"level": g.hierarchy.levels[n], "role": g.hierarchy.roles[n], "true_object": rn(n)}
                 for n in sorted(g.hierarchy.levels)},
        "dropped": g.hierarchy.dropped,
    }
