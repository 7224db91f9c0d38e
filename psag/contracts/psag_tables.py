"""The PSAG tables (DESIGN.md, Data products): nodes v2, edges v1, subtasks v2.

Frames and units: SI, world z-up; positions in m; quaternions (w, x, y, z), unit norm.
nodes: one row per (frame, node). `pos/quat_receptacle` is the node's pose in the frame of its
  `receptacle` node (what transfers to a new scene). `scale` is the extent along the node's
  principal axes (m); `size_nunocs` the same extents divided by the largest one (the per-axis
  proportions that NUNOCS normalizes away). A piece made by a cut is a new node with `parent` set.
  `level` is the interaction level from the hand (0 = the hand, 1 = touched by it, ...; null =
  never interacts). v2: `shape_category`, `shape_index` (row of the shape library, data/shapes/
  <profile>/library.npz, that the graph stage retrieved and fitted) and `shape_similarity` (cosine
  of the embeddings); null where no shape is retrieved (hands, ground truth).
edges: one row per (frame, src, dst, relation). `min_distance` < 0 means penetration. Closest points
  in world and in each node's NUNOCS box ([0, 1]^3 along its principal axes). `contact_points` is
  the contact region on dst (world). `force`/`torque` are exerted by src on dst in the world frame,
  torque about dst's origin; they exist from v1 and are null until the `ground` stage fills them.
subtasks: one row per subtask, frames [start_frame, end_frame), with the constraint change that
  starts it (`trigger`) and the edge it concerns (`src`, `dst`), which are null for `start`. v2: its
  goal, the relations the next subtask starts with: `goal_frame` and `goal_contacts`, the pairs of
  nodes in contact there.
Reading a v1 nodes or subtasks file gives the v2 table with the new columns null; any other
version is refused, naming it.
"""
from __future__ import annotations

import dataclasses
import os
import pathlib

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from .tables import VERSION_KEY, TableContract

VEC3 = pa.list_(pa.float64(), 3)
QUAT = pa.list_(pa.float64(), 4)
POINTS = pa.list_(pa.list_(pa.float32(), 3))

# the role vocabulary of the whole project, in the order of the interaction hierarchy
ROLES = ("hand", "tool", "object", "receptacle", "support", "other")
RELATIONS = frozenset({"contact", "inside", "split"})
TRIGGERS = frozenset({"start", "contact_made", "contact_broken", "split"})


def _f(name, type_, nullable=False, doc=""):
    return pa.field(name, type_, nullable=nullable, metadata={b"doc": doc.encode()} if doc else None)


def _unit_quaternions(*columns):
    def check(table: pa.Table):
        for name in columns:
            col = table.column(name).drop_null() if table.column(name).null_count else table.column(name)
            if len(col) == 0:
                continue
            q = np.asarray(pc.list_flatten(col).to_numpy(zero_copy_only=False)).reshape(-1, 4)
            bad = np.abs(np.linalg.norm(q, axis=1) - 1.0) > 1e-3
            if bad.any():
                return f"column {name!r}: {int(bad.sum())} quaternions are not unit norm"
        return None
    return check


def _frames_ordered(table: pa.Table):
    if len(table) and pc.any(pc.less_equal(table["end_frame"], table["start_frame"])).as_py():
        return "column 'end_frame': every subtask needs end_frame > start_frame"
    return None


@dataclasses.dataclass(frozen=True)
class UpgradingContract(TableContract):
    """A contract that also reads files of its previous version: validated as that version, then given
    the columns added since (all nullable) as nulls."""
    previous: TableContract | None = None

    def read(self, path: str | os.PathLike) -> pa.Table:
        path = pathlib.Path(path)
        if self.previous is not None and path.is_file():
            try:
                version = ((pq.read_schema(path).metadata or {}).get(VERSION_KEY, b"")).decode()
            except (pa.ArrowInvalid, OSError):
                version = None                      # not Parquet: the plain reader names the problem
            if version == str(self.previous.version):
                old = self.previous.read(path)
                for f in self.fields:
                    if f.name not in old.column_names:
                        old = old.append_column(f, pa.nulls(len(old), f.type))
                return self.validate(old.select([f.name for f in self.fields]).cast(self.schema), str(path))
        return super().read(path)


NODE_FIELDS_V1 = (
        _f("frame", pa.int32()), _f("time", pa.float64(), doc="s"),
        _f("node", pa.string(), doc="node id, stable over frames"),
        _f("label", pa.string(), doc="category, e.g. avocado, knife"),
        _f("role", pa.string(), doc="hand | tool | object | receptacle | support | other"),
        _f("level", pa.int8(), nullable=True, doc="interaction level from the hand"),
        _f("parent", pa.string(), nullable=True, doc="node this piece was cut from"),
        _f("pos_world", VEC3, doc="m"), _f("quat_world", QUAT, doc="w, x, y, z"),
        _f("receptacle", pa.string(), nullable=True, doc="node whose frame *_receptacle uses"),
        _f("pos_receptacle", VEC3, nullable=True, doc="m"),
        _f("quat_receptacle", QUAT, nullable=True, doc="w, x, y, z"),
        _f("scale", VEC3, doc="extent along the principal axes, m"),
        _f("size_nunocs", VEC3, nullable=True, doc="scale / max(scale)"),
        _f("n_points", pa.int32(), nullable=True, doc="points or particles behind the estimate"),
)
_NODE_CHECKS = dict(allowed={"role": frozenset(ROLES)}, checks=(_unit_quaternions("quat_world", "quat_receptacle"),))
NODES_V1 = TableContract(name="nodes", version=1, fields=NODE_FIELDS_V1, **_NODE_CHECKS)
NODES = UpgradingContract(
    name="nodes", version=2,
    fields=NODE_FIELDS_V1 + (
        _f("shape_category", pa.string(), nullable=True, doc="category of the retrieved library shape"),
        _f("shape_index", pa.int32(), nullable=True, doc="row of the shape library fitted to the node"),
        _f("shape_similarity", pa.float64(), nullable=True, doc="cosine of the embeddings, retrieval"),
    ),
    previous=NODES_V1, **_NODE_CHECKS)

EDGES = TableContract(
    name="edges", version=1,
    fields=(
        _f("frame", pa.int32()), _f("time", pa.float64(), doc="s"),
        _f("src", pa.string()), _f("dst", pa.string()),
        _f("relation", pa.string(), doc="contact | inside | split"),
        _f("contact", pa.bool_()),
        _f("min_distance", pa.float64(), doc="m, negative = penetration"),
        _f("closest_src", VEC3, nullable=True, doc="world, m"),
        _f("closest_dst", VEC3, nullable=True, doc="world, m"),
        _f("closest_src_nunocs", VEC3, nullable=True, doc="in src's NUNOCS box"),
        _f("closest_dst_nunocs", VEC3, nullable=True, doc="in dst's NUNOCS box"),
        _f("contact_points", POINTS, nullable=True, doc="contact region on dst, world, m"),
        _f("contact_normal", VEC3, nullable=True, doc="unit, world, from dst towards src"),
        _f("contact_area", pa.float64(), nullable=True, doc="m^2"),
        _f("force", VEC3, nullable=True, doc="N, by src on dst, world; null until ground"),
        _f("torque", VEC3, nullable=True, doc="N m, about dst's origin, world; null until ground"),
    ),
    allowed={"relation": RELATIONS},
)

SUBTASK_FIELDS_V1 = (
    _f("subtask", pa.int32(), doc="index in time order"),
    _f("start_frame", pa.int32()), _f("end_frame", pa.int32(), doc="exclusive"),
    _f("t_start", pa.float64(), doc="s"), _f("t_end", pa.float64(), doc="s"),
    _f("label", pa.string(), doc="e.g. approach, cut, pour"),
    _f("trigger", pa.string(), doc="start | contact_made | contact_broken | split"),
    _f("src", pa.string(), nullable=True), _f("dst", pa.string(), nullable=True),
)
_SUBTASK_CHECKS = dict(allowed={"trigger": TRIGGERS}, checks=(_frames_ordered,))
SUBTASKS_V1 = TableContract(name="subtasks", version=1, fields=SUBTASK_FIELDS_V1, **_SUBTASK_CHECKS)
SUBTASKS = UpgradingContract(
    name="subtasks", version=2,
    fields=SUBTASK_FIELDS_V1 + (
        _f("goal_frame", pa.int32(), nullable=True, doc="frame whose relations are the goal"),
        _f("goal_contacts", pa.list_(pa.list_(pa.string(), 2)), nullable=True,
           doc="goal: the node pairs in contact at goal_frame"),
    ),
    previous=SUBTASKS_V1, **_SUBTASK_CHECKS)

TABLES = {c.name: c for c in (NODES, EDGES, SUBTASKS)}
