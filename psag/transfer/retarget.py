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
    # the node the tool acts on (the object it touches most, not the anchor, pieces counted with their
    # whole), None where it touches none but the anchor; its canonical frame where first seen; the
    # node and its pieces; per tool frame, whether the tool touches it (a PSAG contact edge)
    object: str | None = None
    object_label: str | None = None
    object_frame: CanonicalFrame | None = None
    object_family: frozenset = frozenset()
    object_contact: np.ndarray | None = None
    object_contact_points: np.ndarray | None = None   # (T,3) the centroid of those edges' contact regions (NaN: none)
    tool_frames: np.ndarray | None = None             # (T,) the PSAG frames of the tool's rows
    # per tool frame, whether a contact edge joins the tool and the anchor (the knife on the board)
    anchor_contact: np.ndarray | None = None
    divides: bool = False         # the tool divides the object it acts on (a cut: divided())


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
    frames = [r["frame"] for r in trows]
    tool_world = np.stack([pose_matrix(r["pos_world"], r["quat_world"]) for r in trows])
    edges = edges_t.to_pylist()
    force, has_force = _tool_force(edges, tool, frames)
    obj, family, contact, where = acted_on(nodes, edges, tool, anchor, frames)
    orow = _rows(nodes, obj)[0] if obj is not None else None
    in_contact = [f for f, c in zip(frames, contact) if c] if contact is not None else []
    return DemoTrajectory(video, tool, trows[0]["label"], anchor, arows[0]["label"], arows[0]["role"], times,
                          tool_world, force, has_force, frame, obj, orow["label"] if orow else None,
                          _frame(orow, library_points) if orow else None, family, contact, where,
                          np.array(frames, int), touches(edges, tool, anchor, frames),
                          divided(nodes, obj, family, in_contact))


def divided(nodes: list[dict], obj: str | None, family, contact_frames: list[int]) -> bool:
    """Whether the tool divides the object it acts on: the PSAG has pieces of it (its family), or a node of
    its label first seen after the tool first touched it (a piece the hierarchy left unattached)."""
    if obj is None or not contact_frames:
        return False
    if len(family) > 1:
        return True
    label = next(r["label"] for r in nodes if r["node"] == obj)
    first: dict[str, int] = {}
    for r in nodes:
        if r["label"] == label and r["node"] != obj:
            first[r["node"]] = min(first.get(r["node"], 1 << 30), int(r["frame"]))
    return any(f > min(contact_frames) for f in first.values())


def touches(edges: list[dict], a: str, b: str, frames: list[int]) -> np.ndarray:
    """(len(frames),) bool: whether a contact edge joins nodes a and b at each of `frames`."""
    at = {int(e["frame"]) for e in edges if e["relation"] == "contact" and e["contact"] and {e["src"], e["dst"]} == {a, b}}
    return np.array([int(f) in at for f in frames], bool)


def acted_on(nodes: list[dict], edges: list[dict], tool: str, anchor: str,
             frames: list[int]):
    """(the whole node the tool touches in most frames besides the anchor, the hands and their pieces; that
    node with its pieces; per tool frame, whether a contact edge joins the tool and one of them; per tool
    frame, the centroid of those edges' contact regions, NaN where none is recorded). None, empty, None,
    None where the tool touches nothing else."""
    parent = {r["node"]: r["parent"] for r in nodes}

    def root(n):
        seen = set()
        while parent.get(n) and n not in seen:
            seen.add(n)
            n = parent[n]
        return n

    frames_of: dict[str, set] = {}
    regions: dict[tuple[str, int], list] = {}
    for e in edges:
        if e["relation"] != "contact" or not e["contact"] or tool not in (e["src"], e["dst"]):
            continue
        other = e["dst"] if e["src"] == tool else e["src"]
        r = root(other)
        if other == tool or is_hand(other) or r in (anchor, tool) or r not in parent:
            continue
        frames_of.setdefault(r, set()).add(int(e["frame"]))
        if e.get("contact_points"):
            regions.setdefault((r, int(e["frame"])), []).extend(e["contact_points"])
    if not frames_of:
        return None, frozenset(), None, None
    obj = min(frames_of, key=lambda n: (-len(frames_of[n]), n))
    family = frozenset(n for n in parent if root(n) == obj)
    where = np.full((len(frames), 3), np.nan)
    for k, f in enumerate(frames):
        pts = regions.get((obj, int(f)))
        if pts:
            where[k] = np.asarray(pts, float).reshape(-1, 3).mean(0)
    return obj, family, np.array([int(f) in frames_of[obj] for f in frames], bool), where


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
