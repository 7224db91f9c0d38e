"""A Graph as rows of the PSAG Parquet contracts (psag.contracts NODES v2, EDGES, SUBTASKS v2).

Nodes carry the library shape retrieved for their body (pieces share their parent's); subtasks
carry their goal, the contacts the next subtask starts with.

Poses in the receptacle frame use the receptacle node's pose of the same frame (null where the
receptacle is not seen). NUNOCS coordinates of a closest point are its position in the node's box
(node frame, box lower corner `lo`, extents `scale`) normalized to [0, 1]^3.
"""
from __future__ import annotations

import numpy as np

from psag.geometry import quat
from psag.graph.build import Graph, NodeState


def nunocs(state: NodeState, p: np.ndarray) -> list[float]:
    local = state.T[:3, :3].T @ (np.asarray(p) - state.T[:3, 3])
    return ((local - state.lo) / np.maximum(state.scale, 1e-9)).tolist()


def node_rows(g: Graph) -> list[dict]:
    rec = g.hierarchy.receptacle
    rows = []
    for n in sorted(g.states):
        r = g.retrieval.get(n)
        shape = dict(shape_category=r["category"], shape_index=int(r["library_index"]),
                     shape_similarity=float(r["similarity"])) if r else {}
        for t, s in sorted(g.states[n].items()):
            row = dict(frame=t, time=float(g.times[t]), node=n, label=g.labels[n], role=g.hierarchy.roles[n],
                       level=g.hierarchy.levels[n], parent=g.parents.get(n), pos_world=s.T[:3, 3].tolist(),
                       quat_world=quat(s.T[:3, :3]).tolist(), receptacle=None, pos_receptacle=None,
                       quat_receptacle=None, scale=s.scale.tolist(),
                       size_nunocs=(s.scale / s.scale.max()).tolist() if s.scale.max() > 0 else None,
                       n_points=int(s.n_points), **shape)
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
                contact_normal=c.normal.tolist() if c.normal is not None else None,
                contact_area=float(c.area) if c.contact else None, force=None, torque=None))
    for t, pairs in sorted(g.splits.items()):
        for parent, child in pairs:
            rows.append(dict(frame=t, time=float(g.times[t]), src=parent, dst=child, relation="split",
                             contact=False, min_distance=0.0))
    return rows


def subtask_rows(g: Graph) -> list[dict]:
    n = len(g.times)
    dt = float(g.times[1] - g.times[0]) if n > 1 else 0.0
    return [dict(subtask=s.index, start_frame=s.start, end_frame=s.end, t_start=float(g.times[s.start]),
                 t_end=float(g.times[s.end]) if s.end < n else float(g.times[-1]) + dt, label=s.label,
                 trigger=s.trigger, src=s.src, dst=s.dst, goal_frame=min(s.end, n - 1),
                 goal_contacts=sorted(sorted(p) for p in s.goal)) for s in g.subtasks]
