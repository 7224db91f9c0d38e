"""reports/metrics/ground.json: per grounded video (and PSAG source), the loss terms before and after
and the iterations run, the twin's size, and the evaluation where the corpus has ground truth;
then the share of videos meeting the force goals (peak within 25 %, correlation >= 0.8) and whose
optimized and reference replays pass the task's success check."""
from __future__ import annotations

import json
import pathlib

PEAK_GOAL_PCT, CORR_GOAL = 25.0, 0.8


def _video_entry(m: dict) -> dict:
    out = {"actuated": m["actuated"], "twin": {k: m["twin"][k] for k in ("particles", "grid", "dx_m", "dt_s",
                                                                         "substeps_per_action_step", "mass_scale")},
           "action_steps": m["action_steps"], "subtasks": m["subtasks"],
           "iterations": sum(s["iterations"] for s in m["subtasks"])}
    for when in ("before", "after"):
        out[f"loss_{when}"] = {k: round(sum(s[when][k] for s in m["subtasks"]), 6)
                               for k in ("total", "C", "separation", "D", "E")}
    ev = m.get("evaluation")
    if isinstance(ev, str):   # skipped: the video has no ground truth
        out["evaluation"] = ev
    elif ev:
        out["force"] = {c: {k: f.get(k) for k in ("node", "rmse_N", "peak_true_N", "peak_twin_N", "peak_error_pct",
                                                  "correlation")} for c, f in ev["force"].items()}
        out["replay_optimized_success"] = bool(ev["replay_optimized"].get("success"))
        out["replay_reference_success"] = bool(ev["replay_reference"].get("success"))
        out["replay_optimized"], out["replay_reference"] = ev["replay_optimized"], ev["replay_reference"]
    return out


def summary(results) -> dict:
    per: dict[str, dict] = {}
    for name, r in sorted(results.items()):
        m = json.loads(pathlib.Path(r.artifacts["metrics"]).read_text())
        per.setdefault(m["source"], {})[m["video"]] = _video_entry(m)
    out = {"goals": {"peak_error_pct_max": PEAK_GOAL_PCT, "correlation_min": CORR_GOAL}}
    for source, videos in per.items():
        evald = {v: e for v, e in videos.items() if "force" in e}
        forces = [f for e in evald.values() for f in e["force"].values() if f.get("peak_error_pct") is not None]
        out[source] = {
            "videos": videos,
            "evaluated": len(evald),
            "force_peak_within_goal": sum(1 for f in forces if f["peak_error_pct"] <= PEAK_GOAL_PCT),
            "force_correlation_meets_goal": sum(1 for f in forces if (f.get("correlation") or -1) >= CORR_GOAL),
            "tools_compared": len(forces),
            "replay_optimized_success": sum(e["replay_optimized_success"] for e in evald.values()),
            "replay_reference_success": sum(e["replay_reference_success"] for e in evald.values()),
        }
    return out
