"""What the grounding stage writes beside the augmented PSAG: twists, loss terms, the twin's wrench.

twists: one row per (action step, actuated node): its time span, subtask, reference and optimized
  twist (v of the node origin m/s, omega rad/s; world) and the node's pose ending the step.
losses: one row per (subtask, iteration): the terms of Eq. 1 (C: contact KL, separation: a cut's
  cost, D: pose distance, E: work of the actions in J), the weighted total, the gradient's norm
  (null for the final, gradient-free evaluation and for replayed subtasks).
wrench: one row per (action step, collider): the force (N) and torque (N m, about the collider's
  origin) the twin's material exerts on it, world, averaged over the step; the work (J) it does.
"""
from __future__ import annotations

import pyarrow as pa

from psag.contracts import TableContract

VEC3 = pa.list_(pa.float64(), 3)
VEC6 = pa.list_(pa.float64(), 6)
QUAT = pa.list_(pa.float64(), 4)


def _f(name, type_, nullable=False, doc=""):
    return pa.field(name, type_, nullable=nullable, metadata={b"doc": doc.encode()} if doc else None)


TWISTS = TableContract(name="ground_twists", version=1, fields=(
    _f("step", pa.int32()), _f("t_start", pa.float64(), doc="s"), _f("t_end", pa.float64(), doc="s"),
    _f("subtask", pa.int32()), _f("node", pa.string()),
    _f("twist_reference", VEC6, doc="v m/s, omega rad/s, world"), _f("twist", VEC6, doc="optimized"),
    _f("pos_world", VEC3, doc="m, ending the step"), _f("quat_world", QUAT, doc="w, x, y, z"),
))

LOSSES = TableContract(name="ground_losses", version=1, fields=(
    _f("subtask", pa.int32()), _f("iteration", pa.int32()),
    _f("C", pa.float64(), doc="contact KL"), _f("separation", pa.float64()),
    _f("D", pa.float64(), doc="pose distance"), _f("E", pa.float64(), doc="J, work"),
    _f("total", pa.float64()), _f("grad_norm", pa.float64(), nullable=True),
))

WRENCH = TableContract(name="ground_wrench", version=1, fields=(
    _f("step", pa.int32()), _f("t_start", pa.float64(), doc="s"), _f("t_end", pa.float64(), doc="s"),
    _f("collider", pa.string()), _f("kinematic", pa.bool_()),
    _f("force", VEC3, doc="N, by the material on the collider, world"),
    _f("torque", VEC3, doc="N m, about the collider origin, world"),
    _f("work", pa.float64(), doc="J, by the collider on the material"),
    _f("origin", VEC3, doc="m, collider origin ending the step"),
))
