"""Wall time of the corpus, perceive and ground stages with 1 and 2 Dask workers, in one command.

Each stage runs through the generic flow (flows/stage_flow.py) on a local Dask cluster of N worker
processes (flows/engine.py), ci profile, into a fresh workspace per N (nothing cached), one after
another: corpus renders the videos, perceive reads that workspace's corpus, ground reads PSAGs and
the shape library copied from --psag-data (the default run's data/graph and data/shapes/default).
The figure is the ratio of the two walls per stage, measured in the same command; the cluster's
start (worker processes importing the stack) is inside each wall, as it is in `psag run`.

    PYTHONPATH=$PWD .venv/bin/python benchmarks/pipeline.py [--videos a b ...] [--out reports/bench/pipeline.md]
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import shutil
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import yaml  # noqa: E402

from flows import engine  # noqa: E402
from flows.cached import StageFailed  # noqa: E402
from flows.stage_flow import stage_flow  # noqa: E402
from psag import stages  # noqa: E402

STAGES = ("corpus", "perceive", "ground")
VIDEOS = ("cutting_avocado", "cutting_vegetable", "slicing_pizza", "pouring_liquid")


def bench_params(tmp: pathlib.Path, videos, profile: str) -> pathlib.Path:
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["corpus"]["videos"] = {v: params["corpus"]["videos"][v] for v in videos}
    prof = params["profiles"][profile]
    if prof.get("corpus", {}).get("videos"):
        prof["corpus"]["videos"] = {v: prof["corpus"]["videos"][v] for v in videos}
    prof.setdefault("ground", {})["evaluate"] = False   # the PSAGs come from the default run, not this corpus
    path = tmp / "params.yaml"
    path.write_text(yaml.safe_dump(params))
    return path


def run(stage: str, workers: int, root: pathlib.Path, params: pathlib.Path, profile: str) -> dict:
    t0 = time.perf_counter()
    failed: list[str] = []
    with engine.scheduler("local", workers) as address:
        try:
            stage_flow(stages.get(stage), address)(profile=profile, params_path=str(params), root=str(root))
        except StageFailed as e:    # a video the stage refuses is part of a batch: time the rest
            failed = sorted(e.failed)
    wall = time.perf_counter() - t0
    facts = json.loads((root / "reports/bench/timings" / f"{stage}.json").read_text())
    return {"wall_s": round(wall, 1), "items": len(facts) + len(failed), "failed": failed,
            "item_s": round(sum(f.get("seconds", 0.0) for f in facts.values()), 1)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--videos", nargs="+", default=list(VIDEOS))
    ap.add_argument("--psag-data", default="/work/final/data", help="holds graph/<video>/ and shapes/default/")
    ap.add_argument("--stages", nargs="+", default=list(STAGES), choices=STAGES)
    ap.add_argument("--out", default=str(ROOT / "reports/bench/pipeline.md"))
    ap.add_argument("--profile", default="ci", choices=("ci", "default"),
                    help="default: items of the main job's size (a corpus video is about a minute)")
    args = ap.parse_args(argv)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="psag-bench-"))
    params = bench_params(tmp, args.videos, args.profile)
    src = pathlib.Path(args.psag_data)
    results = {s: {} for s in args.stages}
    load = [os.getloadavg()[0]]
    with engine.shared_api():
        for stage in args.stages:
            for n in (1, 2):
                root = tmp / f"workers{n}"
                if stage == "ground":
                    for v in args.videos:
                        shutil.copytree(src / "graph" / v, root / "data/graph" / v, dirs_exist_ok=True)
                    shutil.copytree(src / "shapes/default", root / f"data/shapes/{args.profile}", dirs_exist_ok=True)
                print(f"{stage}, {n} worker(s) ...", flush=True)
                results[stage][n] = run(stage, n, root, params, args.profile)
                load.append(os.getloadavg()[0])
                print(f"  {stage} {n}: {json.dumps(results[stage][n])}", flush=True)
            write(pathlib.Path(args.out), args.videos, results, load, args.profile)   # after each stage: a stopped run keeps its figures
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


def write(out: pathlib.Path, videos, results: dict, load: list[float], profile: str = "ci") -> None:
    rows = []
    done = {stage: r for stage, r in results.items() if 1 in r and 2 in r}
    for stage in results:
        if stage not in done:
            rows.append(f"| {stage} | | | | not measured (the run was stopped for time) | |")
            continue
        one, two = done[stage][1], done[stage][2]
        rows.append(f"| {stage} | {one['items']} | {one['wall_s']} | {two['wall_s']} | "
                    f"**{one['wall_s'] / two['wall_s']:.2f}x** | {one['item_s']} / {two['item_s']} |"
                    + (f" failed: {', '.join(sorted(set(one['failed'] + two['failed'])))}" if one["failed"] or two["failed"] else ""))
    total1 = sum(r[1]["wall_s"] for r in done.values())
    total2 = sum(r[2]["wall_s"] for r in done.values())
    text = f"""# Parallel batches: corpus, perceive and ground on 1 and 2 Dask workers

`PYTHONPATH=$PWD .venv/bin/python benchmarks/pipeline.py --profile {profile}{' --out ' + out.name if out.name != 'pipeline.md' else ''}` ({time.strftime('%Y-%m-%d', time.gmtime())},
{platform.processor() or platform.machine()}, {os.cpu_count()} cores). Each stage runs through the generic flow on a local Dask cluster of 1,
then 2 worker processes (flows/engine.py: Prefect's DaskTaskRunner), {profile} profile, {len(videos)} videos
({', '.join(videos)}), a fresh workspace per worker count (nothing cached). The wall includes the
cluster's start. ground grounds the default run's PSAGs (--psag-data) at {profile} size, evaluation off.

Load average {min(load):.1f} to {max(load):.1f} on {os.cpu_count()} cores (sampled before and after each run). On a
machine shared with other work the kernel shares the CPU per process, so a second worker gains a
further share whatever the core count, and each item slows down when two run at once (see the item
seconds); a load well above the core count makes the ratios say more about that sharing than about
two idle cores.

| stage | items | 1 worker: wall s | 2 workers: wall s | speedup | sum of item seconds (1 / 2 workers) |
|---|---|---|---|---|---|
{chr(10).join(rows)}
| {" + ".join(done) or "none"} | | {total1:.1f} | {total2:.1f} | **{total1 / max(total2, 1e-9):.2f}x** | |

Goal of issue 18: >= 1.7x on 2 cores. The item seconds (each item's own wall) show how much the
items slowed down when two ran at once on this shared machine.

Raw: `{json.dumps(results)}`
"""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(text)


if __name__ == "__main__":
    sys.exit(main())
