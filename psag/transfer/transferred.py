"""The transferred PSAG: the demonstration's graph carried into the cell, at the test objects' size.

Every node but the hands (the robot replaces them) is kept. The anchor becomes the fitted test
object (its fitted category-frame pose, its real extents); the tool and every other node are carried by the NUNOCS map
of the anchor (psag.transfer.nunocs.carry: the same normalised position inside the anchor's box,
the same metric distance beyond its faces, the same orientation relative to the anchor's axes); a node matched to a fitted test object of its category keeps that object's real
extents, scaled over time as the demonstration's node changed. Edges keep their NUNOCS contact
points and relations; their world points, normals and forces are carried by the same map.
Written as the PSAG contracts (nodes, edges, subtasks) in the cell frame: the input of the
re-optimisation of Eq. 1 (psag.ground) with the test objects.
"""
from __future__ import annotations

import pathlib

import numpy as np

from psag.contracts import EDGES, NODES, SUBTASKS
from psag.geometry import pose_matrix, quat
from psag.graph.build import is_hand
from psag.transfer.nunocs import CanonicalFrame, carry


class AnchorMap:
    """Demonstration world -> cell world through the anchor's canonical frames."""

    def __init__(self, demo: CanonicalFrame, test: CanonicalFrame):
        self.demo, self.test = demo, test
        self.R = np.asarray(test.world_from_object)[:3, :3] @ np.asarray(demo.world_from_object)[:3, :3].T

    def point(self, p) -> list[float]:
        return carry(self.demo, self.test, np.asarray(p, float)[None])[0].tolist()

    def points(self, P) -> np.ndarray:
        return carry(self.demo, self.test, np.asarray(P, float))

    def vector(self, v) -> list[float]:
        return (self.R @ np.asarray(v, float)).tolist()

    def pose(self, pos, q) -> tuple[list[float], list[float]]:
        T = pose_matrix(pos, q)
        return self.point(T[:3, 3]), quat(self.R @ T[:3, :3]).tolist()


def first_rows(nodes: list[dict]) -> dict[str, dict]:
    out = {}
    for r in sorted(nodes, key=lambda r: r["frame"]):
        out.setdefault(r["node"], r)
    return out


def match_nodes(nodes: list[dict], skip: set[str], model, amap: AnchorMap, radius: float) -> dict[str, np.ndarray]:
    """Per whole node (not a hand, not in `skip`): the per-axis size ratio (test / demonstration, where first
    seen) of the fitted test object of its category nearest its carried position (within `radius`);
    pieces take their root's ratio."""
    first = first_rows(nodes)
    ratio = {}
    for n, r in first.items():
        if is_hand(n) or n in skip or r["parent"] is not None:
            continue
        p = np.asarray(amap.point(r["pos_world"]))
        cands = [o for o in model.objects if o.category == r["label"]]
        best = min(cands, key=lambda o: np.linalg.norm(o.T[:3, 3] - p), default=None)
        if best is not None and np.linalg.norm(best.T[:3, 3] - p) <= radius:
            ratio[n] = best.extents / np.maximum(np.asarray(r["scale"], float), 1e-9)
    for n, r in first.items():
        root = n
        while first.get(root, {}).get("parent") is not None:
            root = first[root]["parent"]
        if root != n and root in ratio:
            ratio[n] = ratio[root]
    return ratio


def transfer_nodes(nodes: list[dict], anchor: str, anchor_T: np.ndarray, amap: AnchorMap,
                   ratios: dict[str, np.ndarray], shift=None) -> list[dict]:
    """Rows of the transferred nodes; `ratios`: node -> per-axis size ratio of its matched test object;
    `shift`: (node, frame) -> (3,) cell displacement added to the carried position (NodeShift), or None."""
    T_anchor = np.asarray(anchor_T, float)
    out = []
    for r in nodes:
        n = r["node"]
        if is_hand(n):
            continue
        row = dict(r)
        if n == anchor:
            pos, q, scale = T_anchor[:3, 3].tolist(), quat(T_anchor[:3, :3]).tolist(), amap.test.extents
        else:
            pos, q = amap.pose(r["pos_world"], r["quat_world"])
            s = np.asarray(r["scale"], float)
            scale = s * ratios[n] if n in ratios else s * _axis_ratio(amap, q, r["pos_world"])
            if shift is not None:
                pos = (np.asarray(pos, float) + shift(n, r["frame"])).tolist()
        scale = np.asarray(scale, float)
        row.update(pos_world=list(map(float, pos)), quat_world=list(map(float, q)), scale=scale.tolist(),
                   size_nunocs=(scale / scale.max()).tolist())
        out.append(row)
    # poses in the receptacle's frame, recomputed in the cell
    by = {(x["frame"], x["node"]): x for x in out}
    for x in out:
        rec = by.get((x["frame"], x["receptacle"])) if x["receptacle"] else None
        if rec is None:
            x.update(receptacle=None, pos_receptacle=None, quat_receptacle=None)
            continue
        T = np.linalg.inv(pose_matrix(rec["pos_world"], rec["quat_world"])) @ pose_matrix(x["pos_world"], x["quat_world"])
        x.update(pos_receptacle=T[:3, 3].tolist(), quat_receptacle=quat(T[:3, :3]).tolist())
    return out


def _axis_ratio(amap: AnchorMap, q, pos=None) -> np.ndarray:
    """An unmatched node's size change: the stretch of the carry (psag.transfer.nunocs.carry) at the node's
    position, seen along the node's axes: along an anchor axis on which the node's centre lies within the
    anchor's box, the anchor's size ratio; beyond it (a dough over a board's top) 1, the metric distances
    kept there."""
    ratio = amap.test.extents / amap.demo.extents                # along the anchor's axes
    if pos is not None:
        D = np.asarray(amap.demo.world_from_object, float)
        u = (np.asarray(pos, float) - D[:3, 3]) @ D[:3, :3] - np.asarray(amap.demo.com, float)
        ratio = np.where(np.abs(u) <= np.asarray(amap.demo.extents, float) / 2, ratio, 1.0)
    R_anchor = np.asarray(amap.test.world_from_object)[:3, :3]
    A = R_anchor.T @ pose_matrix((0, 0, 0), q)[:3, :3]          # node axes in the anchor's frame
    return np.sqrt((A ** 2).T @ ratio ** 2)


class NodeShift:
    """The displacement the contact-region correction (psag.transfer.run.OnObject) adds to a carried node's
    position: the object the tool acts on and its pieces move by the object's shift, the tool by its shift of
    the frame, every other node not at all."""

    def __init__(self, on, tool: str, family, tool_frames):
        self.on, self.tool, self.family = on, tool, frozenset(family)
        self.at = {int(f): k for k, f in enumerate(tool_frames)}

    def __call__(self, node: str, frame: int) -> np.ndarray:
        if node in self.family:
            return np.asarray(self.on.object_shift, float)
        if node == self.tool and int(frame) in self.at:
            return np.asarray(self.on.tool_shift[self.at[int(frame)]], float)
        return np.zeros(3)


def transfer_edges(edges: list[dict], kept: set[str], amap: AnchorMap, shift=None) -> list[dict]:
    out = []
    moved = shift if shift is not None else (lambda n, f: np.zeros(3))
    for e in edges:
        if e["src"] not in kept or e["dst"] not in kept:
            continue
        r = dict(e)
        for k, n in (("closest_src", e["src"]), ("closest_dst", e["dst"])):
            if r[k] is not None:
                r[k] = (np.asarray(amap.point(r[k])) + moved(n, e["frame"])).tolist()
        if r["contact_points"] is not None:      # the region on dst
            r["contact_points"] = (amap.points(r["contact_points"]) + moved(e["dst"], e["frame"])).astype(np.float32).tolist()
        for k in ("contact_normal", "force", "torque"):
            if r[k] is not None:
                r[k] = amap.vector(r[k])
        out.append(r)
    return out


def write_transferred(folder: pathlib.Path, psag_dir: pathlib.Path, anchor: str, tool: str, anchor_T: np.ndarray,
                      amap: AnchorMap,
                      model, radius: float, shift: "NodeShift | None" = None) -> tuple[dict[str, pathlib.Path], dict]:
    """The transferred PSAG in `folder`, and what was matched (node -> test object id); `shift`: the
    contact-region correction of the tool and the object it acts on (NodeShift), None: the anchor's map alone."""
    from psag.graph.reader import read_psag

    nodes_t, edges, subtasks = read_psag(psag_dir)
    nodes = nodes_t.to_pylist()
    ratios = match_nodes(nodes, {anchor, tool}, model, amap, radius)
    rows = transfer_nodes(nodes, anchor, anchor_T, amap, ratios, shift)
    kept = {r["node"] for r in rows}
    folder.mkdir(parents=True, exist_ok=True)
    paths = {k: folder / f"{k}.parquet" for k in ("nodes", "edges", "subtasks")}
    NODES.write(rows, paths["nodes"])
    EDGES.write(transfer_edges(edges.to_pylist(), kept, amap, shift), paths["edges"])
    SUBTASKS.write(subtasks, paths["subtasks"])
    return paths, {"matched_nodes": sorted(ratios), "nodes": sorted(kept),
                   "moved_onto_test_object": None if shift is None else sorted(shift.family | {shift.tool})}
