"""The execute stage's summary: per method and task, how many trials completed and how the others
ended (status and cause); the time a trial took per method is a run fact (reports/bench/timings/execute.json)."""
from __future__ import annotations

import json
import pathlib
from collections import Counter


def read_statuses(trial_dir: pathlib.Path) -> dict[str, dict]:
    out = {}
    for p in sorted(pathlib.Path(trial_dir).glob("*/status.json")):
        s = json.loads(p.read_text())
        out[s["method"]] = s
    return out


def summarize_trials(per_trial: dict[str, dict], tasks: dict[str, str]) -> dict:
    """per_trial: trial -> {method -> status}; tasks: trial -> task."""
    methods = sorted({m for s in per_trial.values() for m in s})
    by_method = {}
    for m in methods:
        rows = [(t, s[m]) for t, s in sorted(per_trial.items()) if m in s]
        counts = Counter(r["status"] for _, r in rows)
        per_task = {}
        for task in sorted({tasks[t] for t, _ in rows}):
            c = Counter(r["status"] for t, r in rows if tasks[t] == task)
            per_task[task] = {"trials": sum(c.values()), "completed": c.get("completed", 0), "statuses": dict(sorted(c.items()))}
        by_method[m] = {"trials": len(rows), "completed": counts.get("completed", 0),
                        "statuses": dict(sorted(counts.items())), "per_task": per_task,
                        "failures": {t: r["cause"] for t, r in rows if r["status"] != "completed"}}
    return {"trials": len(per_trial), "methods": by_method,
            "note": "status is the robot run's (a force-limit stop, a divergence, no program); success is the evaluate stage's"}
