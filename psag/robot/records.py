"""Rollout records: one Parquet row per (arm, time sample), versioned schema, atomic write.

Frames and units: world frame, SI. Wrenches are [force N, torque N m] exerted by the material
on the tool, about the tool frame's origin; `wrench_measured` comes from the F/T sensor (Drake's
reaction force at the sensor weld), `wrench_engine` is the MPM engine's own number.
"""
from __future__ import annotations

import pyarrow as pa

from psag.contracts import TableContract

Q7 = pa.list_(pa.float64(), 7)
V3 = pa.list_(pa.float64(), 3)
V4 = pa.list_(pa.float64(), 4)
V6 = pa.list_(pa.float64(), 6)


def _f(name, type_, nullable=False):
    return pa.field(name, type_, nullable=nullable)


ROLLOUT = TableContract(
    name="robot_rollout", version=1,
    fields=(
        _f("scenario", pa.string()), _f("arm", pa.string()), _f("tool", pa.string(), True),
        _f("t", pa.float64()), _f("q", Q7), _f("q_desired", Q7),
        _f("tool_pos", V3, True), _f("tool_quat", V4, True),
        _f("p_sim", V3, True), _f("p_cmd", V3, True), _f("f_sim", V3, True),
        _f("wrench_measured", V6, True), _f("wrench_engine", V6, True), _f("stopped", pa.bool_(), True),
    ),
)

_ARRAYS = ("tool_pos", "tool_quat", "p_sim", "p_cmd", "f_sim", "wrench_measured", "wrench_engine")


def rollout_rows(result) -> dict[str, list]:
    cols: dict[str, list] = {f.name: [] for f in ROLLOUT.fields}
    for name, log in result.arms.items():
        n = len(log.t)
        cols["scenario"] += [result.scenario] * n
        cols["arm"] += [name] * n
        cols["tool"] += [log.tool] * n
        cols["t"] += log.t.tolist()
        cols["q"] += log.q.tolist()
        cols["q_desired"] += log.q_desired.tolist()
        for k in _ARRAYS:
            a = getattr(log, k)
            cols[k] += a.tolist() if a is not None else [None] * n
        cols["stopped"] += log.stopped.tolist() if log.stopped is not None else [None] * n
    return cols


def write_rollout(result, path) -> str:
    """Validate and write the rollout's records to `path` (atomically)."""
    return str(ROLLOUT.write(rollout_rows(result), path))


def read_rollout(path) -> pa.Table:
    return ROLLOUT.read(path)
