"""Seconds per video of the `ground` stage, where they go, and what they give (force, replays).

Runs the stage's own items (psag.ground.stage: STAGE.items, STAGE.run_item) in this process, one
video after another, on the PSAGs and corpus of this checkout's data/ at the profile given, with
optional overrides of the `ground` section (--set key=value, e.g. --set iterations=2). Outputs
go to a scratch folder (data/ground_bench/), never to data/ground or the stage's metrics. Prints,
per video: wall seconds and their split (twin, forward, backward, the two evaluation replays), the
process's CPU seconds (what a shared machine's load does not inflate: warp's CPU kernels run in
this one thread; run with OMP_NUM_THREADS=1),
the twin's size, the loss before and after, and the force against the corpus's recorded wrench
(peak error, correlation) and the replays' success; --json writes the same.

    PYTHONPATH=$PWD nice -n 10 .venv/bin/python benchmarks/ground.py --videos cutting_vegetable \\
        --json reports/bench/ground_cutting_vegetable.json
"""
import argparse
import dataclasses
import json
import os
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.append(str(ROOT))


def _value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--videos", nargs="+", required=True)
    ap.add_argument("--profile", default="default")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a `ground` parameter")
    ap.add_argument("--json", help="write the results here")
    ap.add_argument("--cprofile", metavar="FILE", help="also profile the Python side (cProfile stats to FILE)")
    args = ap.parse_args()

    from psag.ground.config import GroundConfig
    from psag.ground.stage import STAGE
    from psag.stage import Workspace, select

    ws = Workspace(ROOT, ROOT / "params.yaml", args.profile)
    cfg = ws.config("ground", GroundConfig)
    over = dict(kv.split("=", 1) for kv in args.set)
    cfg = dataclasses.replace(cfg, **{k: _value(v) for k, v in over.items()})
    scratch = ROOT / "data" / "ground_bench"
    out = {"profile": args.profile, "overrides": over, "load_average_start": os.getloadavg(), "videos": {}}
    for item in select(STAGE.items(cfg, ws), args.videos, "ground"):
        folder = scratch / item.name
        item = dataclasses.replace(item, out_dir=folder, reports=folder)
        t, cpu = time.perf_counter(), time.process_time()
        prof = None
        if args.cprofile:
            import cProfile
            prof = cProfile.Profile()
            prof.enable()
        try:
            res = STAGE.run_item(cfg, item, item.inputs, folder)
        except Exception as exc:    # one video's failure is reported, the others still run
            out["videos"][item.name] = {"error": f"{type(exc).__name__}: {exc}", "seconds": time.perf_counter() - t}
            print(item.name, "FAILED:", exc, flush=True)
            continue
        finally:
            if prof is not None:
                prof.disable()
                prof.dump_stats(args.cprofile)
        m = json.loads(pathlib.Path(res.artifacts["metrics"]).read_text())
        ev = m.get("evaluation") if isinstance(m.get("evaluation"), dict) else {}
        row = {"wall_seconds": round(time.perf_counter() - t, 1), "cpu_seconds": round(time.process_time() - cpu, 1),
               "facts": dict(res.facts), "twin": {k: m["twin"][k] for k in ("particles", "grid", "dx_m", "dt_s",
                                                                           "substeps_per_action_step")},
               "action_steps": m["action_steps"],
               "loss_before": round(sum(s["before"]["total"] for s in m["subtasks"]), 4),
               "loss_after": round(sum(s["after"]["total"] for s in m["subtasks"]), 4),
               "iterations": sum(s["iterations"] for s in m["subtasks"]),
               "force": {c: {k: f.get(k) for k in ("node", "peak_true_N", "peak_twin_N", "peak_error_pct",
                                                   "correlation", "rmse_N")} for c, f in ev.get("force", {}).items()},
               "replay_optimized": ev.get("replay_optimized", {}).get("success"),
               "replay_reference": ev.get("replay_reference", {}).get("success")}
        out["videos"][item.name] = row
        print(item.name, json.dumps(row, indent=1), flush=True)
    out["load_average_end"] = os.getloadavg()
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
