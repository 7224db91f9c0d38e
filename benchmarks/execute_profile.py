"""Where one robot run of the execute stage spends its time: one method of one trial, in this
checkout's data (the trial's stage inputs must exist: graph, ground, shapes of the profile).

    .venv/bin/python benchmarks/execute_profile.py TRIAL METHOD OUT [--profile default] [--kernels]

Without --kernels: cProfile of the whole item (perception, program, rollout), the top functions by
cumulative and own time, and OUT/prof.out for snakeviz or pstats. With --kernels: CPU seconds per warp
kernel (warp's CPU launches are synchronous, so a launch's CPU time is its kernel's). Writes the run's
outputs under OUT, never into data/.
"""
from __future__ import annotations

import argparse
import collections
import cProfile
import dataclasses
import json
import pathlib
import pstats
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("trial")
    ap.add_argument("method")
    ap.add_argument("out", type=pathlib.Path)
    ap.add_argument("--profile", default="default")
    ap.add_argument("--kernels", action="store_true", help="seconds per warp kernel instead of cProfile")
    a = ap.parse_args()

    import warp as wp
    from psag import stages
    from psag.stage import Workspace

    totals, counts = collections.defaultdict(float), collections.Counter()
    if a.kernels:
        launch = wp.launch

        def timed(kernel, dim, *args, **kwargs):
            t = time.process_time()
            r = launch(kernel, dim, *args, **kwargs)
            name = getattr(kernel, "key", str(kernel))
            totals[name] += time.process_time() - t
            counts[name] += 1
            return r

        wp.launch = timed    # psag.sim calls wp.launch at run time
    root = pathlib.Path.cwd()
    ws = Workspace(root, root / "params.yaml", a.profile)
    stage = stages.get("execute")
    cfg = dataclasses.replace(ws.config("execute", stage.config), methods=[a.method])
    item = next((i for i in stage.items(cfg, ws) if i.id == a.trial), None)
    if item is None:
        raise SystemExit(f"execute_profile: no trial {a.trial!r} in profile {a.profile!r} "
                         f"(trials: {', '.join(i.id for i in stage.items(cfg, ws))})")
    item = dataclasses.replace(item, reports=a.out / "_reports")
    a.out.mkdir(parents=True, exist_ok=True)
    prof = None if a.kernels else cProfile.Profile()
    t0 = time.process_time()
    if prof:
        prof.enable()
    result = stage.run_item(cfg, item, item.inputs, a.out)
    if prof:
        prof.disable()
    print(f"{a.trial} {a.method}: {time.process_time() - t0:.1f} CPU s; facts {json.dumps(result.facts)[:600]}")
    if prof:
        prof.dump_stats(str(a.out / "prof.out"))
        for key, n in (("cumulative", 40), ("tottime", 25)):
            pstats.Stats(str(a.out / "prof.out")).sort_stats(key).print_stats(n)
        return
    for name, s in sorted(totals.items(), key=lambda kv: -kv[1]):
        print(f"{name:32s} {s:8.2f} s {counts[name]:8d} launches {1e3 * s / counts[name]:8.3f} ms each")


if __name__ == "__main__":
    main()
