"""Interaction Warping baseline (Biza et al. 2023, "One-shot Imitation Learning via Interaction
Warping"; github.com/ondrejbiza/shapewarping): the demonstration's object warped onto the test
object, the interaction carried through the warp.

As shapewarping does (lib/demo.py, lib/ndf_interface.py): the demonstration's object is a point
cloud (here the anchor's retrieved library shape at the node's extents, in the anchor's canonical
frame), warped onto the test object's observed points (its fitted cluster, in the test anchor's
frame) by coherent point drift (pycpd's DeformableRegistration on clouds normalised by the demo
object's size; shapewarping learns a PCA space of such CPD warps over a category, one demonstration
gives none, so the CPD warp is used directly). The interaction is the PSAG's contact points of the
tool (the contact regions of its contact edges with the material, or any non-hand node): each is
anchored, as shapewarping's "virtual points", to its k nearest object points with the offsets to
them, so it follows the warp (the mean of its warped anchors plus offsets). Per demonstration frame
in contact, a rigid transform carries the tool's pose: its rotation the fit (Kabsch, shapewarping's
best_fit_transform) of that frame's contact region (the contact points and their anchors) onto its
warped image, its translation taking the contact points' centroid onto their warped centroid; frames out of
contact interpolate the neighbouring contact frames' fits (held before the first and after the
last). Ungrounded PSAG, no forces, position control.
"""
from __future__ import annotations

import numpy as np

from psag.execute.methods import MethodContext, MethodError, MethodProgram
from psag.execute.methods.common import (as_method_error, contact_phase, library_points, method_program, planned,
                                         retargeted)

K_NEAREST = 10           # a contact point's anchors on the object (shapewarping's k)
SOURCE_POINTS = 400      # CPD's clouds are thinned to these sizes (evenly, deterministic)
TARGET_POINTS = 800
CPD = dict(alpha=2.0, beta=0.3, w=0.1, max_iterations=150, tolerance=1e-6)   # on clouds of unit size


def _thin(P: np.ndarray, n: int) -> np.ndarray:
    return P if len(P) <= n else P[np.linspace(0, len(P) - 1, n).astype(int)]


def kabsch(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """4x4 rigid transform taking points A onto B (least squares); translation only for fewer than 3 points."""
    T = np.eye(4)
    ca, cb = A.mean(0), B.mean(0)
    if len(A) >= 3:
        U, _, Vt = np.linalg.svd((A - ca).T @ (B - cb))
        d = np.sign(np.linalg.det(Vt.T @ U.T))
        T[:3, :3] = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    T[:3, 3] = cb - T[:3, :3] @ ca
    return T


class Warp:
    """CPD warp of `source` (demo object points) onto `target` (test object points), both in their
    objects' canonical frames, m; `points` carries any points near the source along."""

    def __init__(self, source: np.ndarray, target: np.ndarray, scale: float):
        from pycpd import DeformableRegistration

        self.scale = float(scale)
        self.source = _thin(np.asarray(source, float), SOURCE_POINTS)
        reg = DeformableRegistration(X=_thin(np.asarray(target, float), TARGET_POINTS) / self.scale,
                                     Y=self.source / self.scale, **CPD)
        TY, _ = reg.register()
        self.warped = np.asarray(TY) * self.scale
        self.sigma2 = float(reg.sigma2) * self.scale ** 2
        from scipy.spatial import cKDTree
        self._tree = cKDTree(self.source)

    def anchors(self, P: np.ndarray) -> np.ndarray:
        return self._tree.query(np.atleast_2d(P), k=min(K_NEAREST, len(self.source)))[1]

    def points(self, P: np.ndarray) -> np.ndarray:
        """Each point moved as its k nearest source points move (the mean of their warped positions plus
        the point's offsets to them)."""
        P = np.atleast_2d(np.asarray(P, float))
        knn = self.anchors(P)
        return (self.warped[knn] + (P[:, None] - self.source[knn])).mean(1)

    def region_fit(self, P: np.ndarray) -> np.ndarray:
        """Rigid transform of the contact points P: its rotation the fit of their region (the points and
        their anchors) onto its warped image, its translation taking P's centroid onto its warped one."""
        P = np.atleast_2d(np.asarray(P, float))
        knn = np.unique(self.anchors(P))
        W = self.points(P)
        T = kabsch(np.vstack([P, self.source[knn]]), np.vstack([W, self.warped[knn]]))
        T[:3, 3] = W.mean(0) - T[:3, :3] @ P.mean(0)
        return T


def object_points(row: dict, library) -> np.ndarray:
    """The demonstration node's shape in its canonical frame (origin at its CoM, as psag.transfer.retarget
    frames it): its retrieved library shape at the node's extents."""
    from psag.graph.fit import principal_pose
    from psag.shapes.library import DEFORMABLE

    idx = row.get("shape_index")
    if idx is None or library is None:
        raise MethodError(f"iw: the demonstration's {row['node']!r} has no retrieved shape to warp")
    pts = np.asarray(library[int(idx)], float)
    scale = np.asarray(row["scale"], float)
    if row.get("shape_category") in DEFORMABLE:       # a deformable node's frame: centroid and principal axes
        c, A, ext, _ = principal_pose(pts)
        return ((pts - c) @ A) * scale / np.maximum(ext, 1e-9)
    lo, hi = pts.min(0), pts.max(0)
    return (pts - (lo + hi) / 2) * scale / np.maximum(hi - lo, 1e-9)


def contact_points(psag_dir, tool: str, frames: np.ndarray, material_first: bool = True) -> dict[int, np.ndarray]:
    """Per frame (index into `frames`), the demonstration's contact points of the tool on what it
    touches (world): the contact regions of its contact edges (material first, else any non-hand)."""
    from psag.graph.build import is_hand
    from psag.graph.reader import read_psag
    from psag.shapes.library import DEFORMABLE

    nodes, edges, _ = read_psag(psag_dir)
    cat = {}
    for r in nodes.to_pylist():
        cat.setdefault(r["node"], r.get("shape_category") or r["label"])
    at = {int(f): k for k, f in enumerate(frames)}
    out: dict[int, list] = {}
    picked = []
    for e in edges.to_pylist():
        if e["relation"] != "contact" or not e["contact"] or tool not in (e["src"], e["dst"]):
            continue
        other = e["dst"] if e["src"] == tool else e["src"]
        if is_hand(other) or int(e["frame"]) not in at:
            continue
        if e["src"] == tool:
            pts = e["contact_points"] or ([e["closest_dst"]] if e["closest_dst"] else [])
        else:
            pts = [e["closest_src"]] if e["closest_src"] else []
        if pts:
            picked.append((cat.get(other) in DEFORMABLE, at[int(e["frame"])], pts))
    if material_first and any(m for m, _, _ in picked):
        picked = [p for p in picked if p[0]]
    for _, k, pts in picked:
        out.setdefault(k, []).extend(pts)
    return {k: np.asarray(v, float) for k, v in out.items()}


def interpolated(fits: dict[int, np.ndarray], n: int) -> np.ndarray:
    """(n,4,4): the fits at their frames, interpolated between (position linear, rotation slerp), held at the ends."""
    from scipy.spatial.transform import Rotation, Slerp

    ks = np.array(sorted(fits))
    F = np.stack([fits[k] for k in ks])
    t = np.clip(np.arange(n), ks[0], ks[-1]).astype(float)
    out = np.tile(np.eye(4), (n, 1, 1))
    for i in range(3):
        out[:, i, 3] = np.interp(t, ks, F[:, i, 3])
    out[:, :3, :3] = F[0, :3, :3] if len(ks) == 1 else Slerp(ks, Rotation.from_matrix(F[:, :3, :3]))(t).as_matrix()
    return out


def com_frame(frame) -> np.ndarray:
    """World from the canonical frame with its origin at the CoM."""
    T = np.array(frame.world_from_object, float)
    T[:3, 3] = T[:3, :3] @ np.asarray(frame.com, float) + T[:3, 3]
    return T


def warped_tool_path(ctx: MethodContext, rt) -> tuple[np.ndarray, Warp, dict]:
    """(T,4,4) the tool's poses carried through the warp of the demo anchor onto the test anchor (cell)."""
    from psag.graph.reader import read_psag

    nodes = read_psag(ctx.demo_graph)[0].to_pylist()
    rows = sorted((r for r in nodes if r["node"] == rt.demo.anchor), key=lambda r: r["frame"])
    source = object_points(rows[0], library_points(ctx))
    D, E = com_frame(rt.demo.anchor_frame), com_frame(rt.frame)
    target = (np.asarray(rt.anchor.points, float) - E[:3, 3]) @ E[:3, :3]
    warp = Warp(source, target, float(np.max(rt.demo.anchor_frame.extents)))
    tool_frames = np.array(sorted(r["frame"] for r in nodes if r["node"] == rt.demo.tool))
    contacts = contact_points(ctx.demo_graph, rt.demo.tool, tool_frames)
    if not contacts:
        raise MethodError(f"iw: the PSAG has no contact points of its tool {rt.demo.tool!r} to carry through the warp")
    D_inv = np.linalg.inv(D)
    fits = {k: warp.region_fit((P - D[:3, 3]) @ D[:3, :3]) for k, P in contacts.items()}
    A = interpolated(fits, len(rt.demo.times))
    X = E @ A @ (D_inv @ rt.demo.tool_world)
    facts = {"warp_sigma2_m2": round(warp.sigma2, 8), "contact_frames": len(contacts),
             "source_points": len(warp.source), "target_points": int(min(len(target), TARGET_POINTS))}
    return X, warp, facts


def program(ctx: MethodContext) -> MethodProgram:
    with as_method_error("iw"):
        rt = retargeted(ctx, ctx.demo_graph)
        X, _, facts = warped_tool_path(ctx, rt)
        pp = planned(ctx, X, rt.demo.times, None, rt.demo.tool_label, rt.frame.world_from_object[:3, 3], "iw")
        phase = contact_phase(ctx.demo_graph, rt.demo.tool, rt.demo.tool_world)
    return method_program(pp, phase, "position", {"method": "iw", "psag": str(ctx.demo_graph), "anchor": rt.anchor.id,
                                                  "warp": facts})
