"""The PSAG tables (DESIGN.md, Data products): nodes v3, edges v2, subtasks v3.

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
v3 (what grounding and transfer need): nodes carry `pose_frame` (the world their poses are in:
`table`, z-up with the table top at z = 0, or `camera0`, camera 0's frame), `material` (the engine
preset of the node's category, psag.sim.MATERIALS; null for rigid bodies), `mass_kg` and `com_node`
(estimated mass and centre of mass, node frame), the NUNOCS canonical frame of the category
(`nunocs_origin`, node frame, the centre of mass; `nunocs_extent`, the per-axis normalisation:
n = (p_node - origin) / extent) and, for deformables at key frames, `points` (world). Edges v2:
`contact_weights`, the smoothed contact distribution over `contact_points` (sums to 1). Subtasks v3:
`expected_pieces`, for a cut, the pieces of the cut body at its goal.
Reading a file of an older version gives the current table with the columns added since null; any
other version is refused, naming it.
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
    """A contract that also reads files of its previous versions (a chain): validated as that version,
    then given the columns added since (all nullable) as nulls."""
    previous: TableContract | None = None

    def read(self, path: str | os.PathLike) -> pa.Table:
        path = pathlib.Path(path)
        if self.previous is not None and path.is_file():
            try:
                version = ((pq.read_schema(path).metadata or {}).get(VERSION_KEY, b"")).decode()
            except (pa.ArrowInvalid, OSError):
                version = None                      # not Parquet: the plain reader names the problem
            if version != str(self.version) and self.previous.reads(version):
                old = self.previous.read(path)
                for f in self.fields:
                    if f.name not in old.column_names:
                        old = old.append_column(f, pa.nulls(len(old), f.type))
                return self.validate(old.select([f.name for f in self.fields]).cast(self.schema), str(path))
        return super().read(path)

    def reads(self, version: str | None) -> bool:
        return super().reads(version) or (self.previous is not None and self.previous.reads(version))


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
NODE_FIELDS_V2 = NODE_FIELDS_V1 + (
        _f("shape_category", pa.string(), nullable=True, doc="category of the retrieved library shape"),
        _f("shape_index", pa.int32(), nullable=True, doc="row of the shape library fitted to the node"),
        _f("shape_similarity", pa.float64(), nullable=True, doc="cosine of the embeddings, retrieval"),
)
NODES_V2 = UpgradingContract(name="nodes", version=2, fields=NODE_FIELDS_V2, previous=NODES_V1, **_NODE_CHECKS)
POSE_FRAMES = frozenset({"table", "camera0"})
NODES = UpgradingContract(
    name="nodes", version=3,
    fields=NODE_FIELDS_V2 + (
        _f("pose_frame", pa.string(), nullable=True, doc="table (z-up, table top z = 0) | camera0"),
        _f("material", pa.string(), nullable=True, doc="engine preset of the category; null = rigid"),
        _f("mass_kg", pa.float64(), nullable=True, doc="estimated mass"),
        _f("com_node", VEC3, nullable=True, doc="estimated centre of mass, node frame, m"),
        _f("nunocs_origin", VEC3, nullable=True, doc="NUNOCS origin (the centre of mass), node frame, m"),
        _f("nunocs_extent", VEC3, nullable=True, doc="NUNOCS per-axis normalisation, m"),
        _f("points", POINTS, nullable=True, doc="deformables at key frames: the node's points, world, m"),
    ),
    previous=NODES_V2, allowed={"role": frozenset(ROLES), "pose_frame": POSE_FRAMES},
    checks=_NODE_CHECKS["checks"])

EDGE_FIELDS_V1 = (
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
)
EDGES_V1 = TableContract(name="edges", version=1, fields=EDGE_FIELDS_V1, allowed={"relation": RELATIONS})
EDGES = UpgradingContract(
    name="edges", version=2,
    fields=EDGE_FIELDS_V1 + (
        _f("contact_weights", pa.list_(pa.float32()), nullable=True,
           doc="smoothed contact distribution over contact_points, sums to 1"),
    ),
    previous=EDGES_V1, allowed={"relation": RELATIONS})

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
SUBTASK_FIELDS_V2 = SUBTASK_FIELDS_V1 + (
        _f("goal_frame", pa.int32(), nullable=True, doc="frame whose relations are the goal"),
        _f("goal_contacts", pa.list_(pa.list_(pa.string(), 2)), nullable=True,
           doc="goal: the node pairs in contact at goal_frame"),
)
SUBTASKS_V2 = UpgradingContract(name="subtasks", version=2, fields=SUBTASK_FIELDS_V2, previous=SUBTASKS_V1,
                                **_SUBTASK_CHECKS)
SUBTASKS = UpgradingContract(
    name="subtasks", version=3,
    fields=SUBTASK_FIELDS_V2 + (
        _f("expected_pieces", pa.int32(), nullable=True, doc="a cut: pieces of the cut body at the goal"),
    ),
    previous=SUBTASKS_V2, **_SUBTASK_CHECKS)

TABLES = {c.name: c for c in (NODES, EDGES, SUBTASKS)}
