"""A Graph as rows of the PSAG Parquet contracts (psag.contracts NODES v3, EDGES v2, SUBTASKS v3).

Nodes carry the library shape retrieved for their body (pieces share their parent's), the world
their poses are in, their material, mass and centre of mass estimates (psag.graph.physical), the
NUNOCS canonical frame (origin at the centre of mass, axes the node's: the category frame of a rigid
node, principal axes of a deformable one, normalised per axis by its extents) and, for deformables
at the key frames (subtask starts and goals, first and last seen), their points. Edges carry the
contact distribution; subtasks carry their goal, the contacts the next subtask starts with, and
for a cut the pieces of the cut body there.

Poses in the receptacle frame use the receptacle node's pose of the same frame (null where the
receptacle is not seen). NUNOCS coordinates of a closest point are its position in the node's box
(node frame, box lower corner `lo`, extents `scale`) normalized to [0, 1]^3.
"""
from __future__ import annotations

import numpy as np

from psag.geometry import quat
from psag.graph.build import Graph, NodeState
from psag.graph.physical import mass_and_com, material_of


def nunocs(state: NodeState, p: np.ndarray) -> list[float]:
    local = state.T[:3, :3].T @ (np.asarray(p) - state.T[:3, 3])
    return ((local - state.lo) / np.maximum(state.scale, 1e-9)).tolist()


def key_frames(g: Graph) -> set[int]:
    """Subtask starts and goals: the frames a twin is built at or checked against."""
    n = len(g.times)
    return {s.start for s in g.subtasks} | {min(s.end, n - 1) for s in g.subtasks}


def node_rows(g: Graph, pose_frame: str = "table") -> list[dict]:
    rec = g.hierarchy.receptacle
    keys = key_frames(g)
    rows = []
    for n in sorted(g.states):
        r = g.retrieval.get(n)
        shape = dict(shape_category=r["category"], shape_index=int(r["library_index"]),
                     shape_similarity=float(r["similarity"])) if r else {}
        category = r["category"] if r else None
        deformable = bool(r and r["deformable"]) and n not in g.models
        rigid = mass_and_com(g.models[n], category) if n in g.models else None
        seen = sorted(g.states[n])
        for t, s in sorted(g.states[n].items()):
            local = None if rigid or s.points is None else (s.points - s.T[:3, 3]) @ s.T[:3, :3]
            mass, com = rigid if rigid else (mass_and_com(local, category) if local is not None else (None, None))
            row = dict(frame=t, time=float(g.times[t]), node=n, label=g.labels[n], role=g.hierarchy.roles[n],
                       level=g.hierarchy.levels[n], parent=g.parents.get(n), pos_world=s.T[:3, 3].tolist(),
                       quat_world=quat(s.T[:3, :3]).tolist(), receptacle=None, pos_receptacle=None,
                       quat_receptacle=None, scale=s.scale.tolist(),
                       size_nunocs=(s.scale / s.scale.max()).tolist() if s.scale.max() > 0 else None,
                       n_points=int(s.n_points), pose_frame=pose_frame, material=material_of(category),
                       mass_kg=mass, com_node=com.tolist() if com is not None else None,
                       nunocs_origin=com.tolist() if com is not None else None,
                       nunocs_extent=s.scale.tolist() if com is not None and s.scale.min() > 0 else None,
                       points=(s.points.tolist() if deformable and s.points is not None
                               and (t in keys or t in (seen[0], seen[-1])) else None), **shape)
            rs = g.states.get(rec, {}).get(t) if rec else None
            if rs is not None:
                T = np.linalg.inv(rs.T) @ s.T
                row.update(receptacle=rec, pos_receptacle=T[:3, 3].tolist(), quat_receptacle=quat(T[:3, :3]).tolist())
            rows.append(row)
    return rows


def edge_rows(g: Graph) -> list[dict]:
    rows = []
    for t in sorted(g.contacts):
        for c in g.contacts[t]:
            ss, ds = g.states[c.src].get(t), g.states[c.dst].get(t)
            rows.append(dict(
                frame=t, time=float(g.times[t]), src=c.src, dst=c.dst, relation="contact", contact=bool(c.contact),
                min_distance=float(c.min_distance), closest_src=c.closest_src.tolist(), closest_dst=c.closest_dst.tolist(),
                closest_src_nunocs=nunocs(ss, c.closest_src) if ss else None,
                closest_dst_nunocs=nunocs(ds, c.closest_dst) if ds else None,
                contact_points=c.region.astype(np.float32).tolist() if len(c.region) else None,
                contact_weights=c.weights.astype(np.float32).tolist() if len(c.region) else None,
                contact_normal=c.normal.tolist() if c.normal is not None else None,
                contact_area=float(c.area) if c.contact else None, force=None, torque=None))
    for t, pairs in sorted(g.splits.items()):
        for parent, child in pairs:
            rows.append(dict(frame=t, time=float(g.times[t]), src=parent, dst=child, relation="split",
                             contact=False, min_distance=0.0))
    return rows


def root(g: Graph, name: str) -> str:
    while name in g.parents:
        name = g.parents[name]
    return name


def pieces_at(g: Graph, body: str, frame: int) -> int:
    """How many pieces of `body` (itself included) exist by `frame`: itself and those split off by then."""
    born = {c: t for t, pairs in g.splits.items() for _, c in pairs}
    return 1 + sum(1 for c in g.parents if root(g, c) == body and born.get(c, frame + 1) <= frame)


def subtask_rows(g: Graph) -> list[dict]:
    n = len(g.times)
    dt = float(g.times[1] - g.times[0]) if n > 1 else 0.0
    return [dict(subtask=s.index, start_frame=s.start, end_frame=s.end, t_start=float(g.times[s.start]),
                 t_end=float(g.times[s.end]) if s.end < n else float(g.times[-1]) + dt, label=s.label,
                 trigger=s.trigger, src=s.src, dst=s.dst, goal_frame=min(s.end, n - 1),
                 goal_contacts=sorted(sorted(p) for p in s.goal),
                 expected_pieces=pieces_at(g, root(g, s.src), min(s.end, n - 1)) if s.trigger == "split" else None)
            for s in g.subtasks]
