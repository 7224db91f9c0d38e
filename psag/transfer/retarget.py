"""The demonstration's tool trajectory, read from its PSAG, relative to its anchor object.

The anchor is the PSAG's receptacle (the object acted on: the board, the cup), or, where the
receptacle is a hand (the avocado held by the other hand) or none was inferred, the object, else
another whole, non-hand body. Its canonical frame is
taken where it is first seen, before the tool acts on it; the tool's category-frame poses of
every frame it is seen in are expressed relative to that frame. The canonical frame of a rigid
node: its category frame, the centre of its fitted shape's box as the CoM (the library shape the
graph stage retrieved, scaled per axis to the node's extents), the node's extents; of a
deformable node: its centroid and principal axes and extents; either stood upright on the table
(psag.transfer.nunocs.CanonicalFrame.level: an object at rest has its category frame z-up, and a
fit that lies a cup on its side would carry a height above its rim as a distance beside it).
"""
from __future__ import annotations

import pathlib
from dataclasses import dataclass

import numpy as np

from psag.graph.reader import read_psag
from psag.geometry import pose_matrix
from psag.graph.build import is_hand
from psag.shapes.library import DEFORMABLE
from psag.transfer.errors import TransferError
from psag.transfer.nunocs import CanonicalFrame


@dataclass
class DemoTrajectory:
    video: str
    tool: str                     # node id
    tool_label: str
    anchor: str                   # node id
    anchor_label: str
    anchor_role: str
    times: np.ndarray             # (T,) s
    tool_world: np.ndarray        # (T,4,4) demo world (the PSAG's table frame)
    force: np.ndarray             # (T,3) N, force the tool exerts on the anchor side (zeros where the PSAG has none)
    has_force: bool
    anchor_frame: CanonicalFrame


def _rows(nodes, node: str) -> list[dict]:
    return sorted((r for r in nodes if r["node"] == node), key=lambda r: r["frame"])


def _frame(row: dict, library_points: np.ndarray | None) -> CanonicalFrame:
    T = pose_matrix(row["pos_world"], row["quat_world"])
    scale = np.asarray(row["scale"], float)
    cat, idx = row.get("shape_category"), row.get("shape_index")
    if cat is None or cat in DEFORMABLE or idx is None or library_points is None:
        return CanonicalFrame(T, np.zeros(3), scale).level()
    pts = library_points[int(idx)]
    lo, hi = pts.min(0), pts.max(0)
    cen = pts.mean(0)
    com = cen + ((lo + hi) / 2 - cen) * scale / np.maximum(hi - lo, 1e-9)
    return CanonicalFrame(T, com, scale).level()


def read_demo(video: str, psag_dir: pathlib.Path, library_points: np.ndarray | None) -> DemoTrajectory:
    if not (pathlib.Path(psag_dir) / "nodes.parquet").is_file():
        raise TransferError(f"video {video!r}: no PSAG at {psag_dir} (nodes.parquet missing); run its stage first")
    nodes_t, edges_t, _ = read_psag(psag_dir)
    nodes = nodes_t.to_pylist()
    tools = sorted({r["node"] for r in nodes if r["role"] == "tool"}, key=lambda n: -len(_rows(nodes, n)))
    if not tools:
        raise TransferError(f"video {video!r}: the PSAG has no tool node (roles: {sorted({r['role'] for r in nodes})})")
    tool = tools[0]
    anchor = _anchor(nodes, tool)
    if anchor is None:
        raise TransferError(f"video {video!r}: the PSAG has no object besides hands and its tool to anchor on")
    arows, trows = _rows(nodes, anchor), _rows(nodes, tool)
    frame = _frame(arows[0], library_points)
    times = np.array([r["time"] for r in trows], float)
    tool_world = np.stack([pose_matrix(r["pos_world"], r["quat_world"]) for r in trows])
    force, has_force = _tool_force(edges_t.to_pylist(), tool, [r["frame"] for r in trows])
    return DemoTrajectory(video, tool, trows[0]["label"], anchor, arows[0]["label"], arows[0]["role"], times,
                          tool_world, force, has_force, frame)


ANCHOR_ROLES = ("receptacle", "object", "other")


def _anchor(nodes: list[dict], tool: str) -> str | None:
    """The receptacle unless it is a hand; else the object; else another still object (whole bodies,
    not pieces), the one seen longest."""
    for role in ANCHOR_ROLES:
        cands = sorted({r["node"] for r in nodes if r["role"] == role and r["parent"] is None
                        and r["node"] != tool and not is_hand(r["node"])}, key=lambda n: -len(_rows(nodes, n)))
        if cands:
            return cands[0]
    return None


def _tool_force(edges: list[dict], tool: str, frames: list[int]) -> tuple[np.ndarray, bool]:
    """Per frame, the sum of the forces the tool exerts (edges with src = tool); zeros where the
    PSAG carries none (the graph stage leaves them null until `ground` fills them)."""
    F = np.zeros((len(frames), 3))
    at = {f: i for i, f in enumerate(frames)}
    seen = False
    for e in edges:
        if e["force"] is None or e["frame"] not in at:
            continue
        if e["src"] == tool:
            F[at[e["frame"]]] += e["force"]
            seen = True
        elif e["dst"] == tool:
            F[at[e["frame"]]] -= e["force"]
            seen = True
    return F, seen
