"""reports/metrics/transfer.json: the scenes' metrics and their summary against the issue's goals."""
from __future__ import annotations

import numpy as np

GOALS = {"calibration_mm": 3.0, "calibration_deg": 0.3, "pose_mm": 10.0, "pose_deg": 5.0, "size": 0.10}


def _stats(v: list[float]) -> dict | None:
    v = [x for x in v if x is not None]
    if not v:
        return None
    a = np.asarray(v, float)
    return {"n": int(len(a)), "median": round(float(np.median(a)), 4), "max": round(float(a.max()), 4)}


def _losses(r) -> dict | str | None:
    """Eq. 1's total before and after, summed over the subtasks (or why it did not run)."""
    if not isinstance(r, dict):
        return r
    if "error" in r:
        return r["error"]
    subs = r.get("subtasks") or []
    return {"before": round(sum(x["before"]["total"] for x in subs), 6),
            "after": round(sum(x["after"]["total"] for x in subs), 6), "program_from": r.get("program_from")}


def summarize_scenes(per: dict[str, dict | None]) -> dict:
    cal_mm, cal_deg, pos, rot, size, size_mean, cat = [], [], [], [], [], [], []
    anchor_pos, anchor_rot, anchor_size = [], [], []
    prog = {}
    for scene, m in per.items():
        if not m:
            continue
        for c in (m.get("calibration") or {}).values():
            if c.get("calibrated"):
                cal_mm.append(c["position_mm"])
                cal_deg.append(c["rotation_deg"])
        test_anchor = (m.get("retarget") or {}).get("test_anchor")
        for o in (m.get("objects") or {}).values():
            if not o.get("found"):
                continue
            pos.append(o["position_mm"])
            rot.append(o["rotation_deg"])
            size.append(o["size_error"])
            size_mean.append(o["size_error_mean"])
            cat.append(bool(o["category_correct"]))
            if o.get("fitted") == test_anchor:
                anchor_pos.append(o["position_mm"])
                anchor_rot.append(o["rotation_deg"])
                anchor_size.append(o["size_error"])
        if m.get("program"):
            prog[scene] = m["program"]
    n = len(per)
    ok = [p for p in prog.values() if "error" not in p]
    found = [o for m in per.values() if m for o in (m.get("objects") or {}).values()]
    within = lambda v, g: None if not [x for x in v if x is not None] else round(
        float(np.mean([x <= g for x in v if x is not None])), 3)
    return {
        "goals": GOALS,
        "scenes": per,
        "scenes_total": n,
        "scenes_with_program": len(ok),
        "failed_scenes": {s: (m or {}).get("error", "not run or failed") for s, m in sorted(per.items())
                          if not m or "error" in m or (m.get("program") or {}).get("error")},
        "calibration": {"position_mm": _stats(cal_mm), "rotation_deg": _stats(cal_deg),
                        "within_goal": within([max(a / GOALS["calibration_mm"], b / GOALS["calibration_deg"])
                                               for a, b in zip(cal_mm, cal_deg)], 1.0)},
        "objects": {"found": f"{sum(o.get('found', False) for o in found)}/{len(found)}",
                    "category_accuracy": round(float(np.mean(cat)), 3) if cat else None,
                    "position_mm": _stats(pos), "rotation_deg": _stats(rot), "size_error": _stats(size),
                    "size_error_mean_over_axes": _stats(size_mean),
                    "position_within_goal": within(pos, GOALS["pose_mm"]),
                    "rotation_within_goal": within(rot, GOALS["pose_deg"]),
                    "size_within_goal": within(size, GOALS["size"])},
        "anchors": {"position_mm": _stats(anchor_pos), "rotation_deg": _stats(anchor_rot), "size_error": _stats(anchor_size)},
        "program": {"scenes_with_program": f"{len(ok)}/{n}",
                    "ik_success_rate": round(float(np.mean([p.get("ik_success_rate", 0.0) for p in prog.values()])), 3)
                    if prog else None,
                    "worst_key_residual_mm": max((p["worst_key_residual_mm"] for p in ok), default=None),
                    "worst_key_residual_deg": max((p["worst_key_residual_deg"] for p in ok), default=None),
                    "worst_track_residual_mm": max((p["worst_track_residual_mm"] for p in ok), default=None),
                    "worst_track_residual_deg": max((p["worst_track_residual_deg"] for p in ok), default=None),
                    "min_arm_clearance_m": min((p["min_arm_clearance_m"] for p in ok), default=None),
                    "within_limits": all(p["within_limits"] for p in ok) if ok else None},
        "reoptimisation": {s: {"reoptimised": bool(m.get("reoptimised")), "loss": _losses(m.get("reoptimisation"))}
                           for s, m in sorted(per.items()) if m},
    }
