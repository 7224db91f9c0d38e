"""The execute stage's tables: the rollout per arm and control step, the observables per exchange step.

World (cell) frame, SI units. Wrenches are [force N, torque N m] the material exerts on the tool about
its frame's origin: `wrench` as the F/T sensor measures it, `wrench_engine` the MPM engine's own number.
"""
from __future__ import annotations

import numpy as np
import pyarrow as pa

from psag.contracts import TableContract

Q7 = pa.list_(pa.float64(), 7)
V3 = pa.list_(pa.float64(), 3)
V4 = pa.list_(pa.float64(), 4)
V6 = pa.list_(pa.float64(), 6)


def _f(name, type_, nullable=False, doc=""):
    return pa.field(name, type_, nullable=nullable, metadata={b"doc": doc.encode()} if doc else None)


ROLLOUT = TableContract(
    name="execute_rollout", version=1,
    fields=(_f("arm", pa.string()), _f("tool", pa.string(), True), _f("time", pa.float64(), doc="s"),
            _f("q", Q7, doc="rad"), _f("q_desired", Q7, doc="rad"),
            _f("tool_pos", V3, True, "m"), _f("tool_quat", V4, True, "w, x, y, z"),
            _f("p_sim", V3, True, "m, planned (Eq. 2)"), _f("p_cmd", V3, True, "m, commanded (Eq. 2)"),
            _f("f_sim", V3, True, "N, planned force of the material on the tool"),
            _f("wrench", V6, True, "measured (sensor): force N, torque N m of the material on the tool"),
            _f("wrench_engine", V6, True, "the MPM engine's wrench on the tool"),
            _f("stopped", pa.bool_(), True, "the force limit stopped the arm")),
)

OBSERVABLES = TableContract(
    name="execute_observables", version=1,
    fields=(_f("time", pa.float64(), doc="s, end of the exchange step"),
            _f("tool_force_N", pa.float64(), doc="|material force on the tool|"),
            _f("support_force_N", pa.float64(),
               doc="|Drake contact force on the tool (sensor minus engine)| + |material force on the supports|"),
            _f("tool_contact", pa.bool_(), doc="tool within execute.contact_distance_m of the material"),
            _f("contact_expected", pa.bool_(), doc="the method's plan has the tool in contact"),
            _f("obstacle_min_m", pa.float64(), doc="min signed distance tool -> obstacle surface; NaN: none")),
)


def rollout_rows(result) -> dict[str, list]:
    cols: dict[str, list] = {f.name: [] for f in ROLLOUT.fields}
    for name in sorted(result.arms):
        log = result.arms[name]
        n = len(log.t)
        cols["arm"] += [name] * n
        cols["tool"] += [log.tool] * n
        cols["time"] += log.t.tolist()
        cols["q"] += log.q.tolist()
        cols["q_desired"] += log.q_desired.tolist()
        for key, attr in (("tool_pos", "tool_pos"), ("tool_quat", "tool_quat"), ("p_sim", "p_sim"),
                          ("p_cmd", "p_cmd"), ("f_sim", "f_sim"), ("wrench", "wrench_measured"),
                          ("wrench_engine", "wrench_engine")):
            a = getattr(log, attr)
            cols[key] += np.asarray(a, float).tolist() if a is not None else [None] * n
        cols["stopped"] += log.stopped.tolist() if log.stopped is not None else [None] * n
    return cols
