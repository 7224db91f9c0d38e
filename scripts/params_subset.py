"""Write a copy of params.yaml whose `execute` section runs a subset of Table I: some test scenes, some
methods, fewer trials per scene (the default profile's full execute stage is 160 robot runs, about 2.5-3 h
on two cores).

    .venv/bin/python scripts/params_subset.py --out /tmp/subset.yaml \
        --scenes cutting_vegetable_banana,slicing_pizza_flatbread --methods psag,yodo --trials 1
    PSAG_WORKERS=2 .venv/bin/psag run execute --params /tmp/subset.yaml
    .venv/bin/psag run evaluate --params /tmp/subset.yaml

A trial keeps its id and seed (its folder is the full stage's data/execute/<trial>, overwritten by either
run; their cache keys differ, since the methods are part of a trial's params), and evaluate writes the
subset's Table I into reports/evaluate: use a checkout whose reports you do not mean to commit. Only the
default profile's sections are changed.
"""
from __future__ import annotations

import argparse
import pathlib
import sys

import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]


def subset(params: dict, scenes: list[str] | None, methods: list[str] | None, trials: int | None,
           meshcat: bool) -> dict:
    from psag.execute.methods import METHODS

    ex = params.get("execute")
    if not isinstance(ex, dict):
        raise SystemExit("params_subset: the parameter file has no execute section")
    if scenes:
        unknown = sorted(set(scenes) - set(ex["scenes"]))
        if unknown:
            raise SystemExit(f"params_subset: scene(s) {unknown} are not among execute.scenes {ex['scenes']}")
        ex["scenes"] = list(scenes)
    if methods:
        unknown = sorted(set(methods) - set(METHODS))
        if unknown:
            raise SystemExit(f"params_subset: method(s) {unknown} unknown; methods: {sorted(METHODS)}")
        ex["methods"] = list(methods)
    if trials is not None:
        if trials < 1:
            raise SystemExit(f"params_subset: --trials must be at least 1, got {trials}")
        ex["trials_per_scene"] = int(trials)
    ex["meshcat"] = bool(meshcat)
    return params


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default=str(ROOT / "params.yaml"))
    ap.add_argument("--out", required=True, help="where to write the subset's parameter file")
    ap.add_argument("--scenes", help="comma-separated test scenes (default: all of execute.scenes)")
    ap.add_argument("--methods", help="comma-separated methods (default: all of execute.methods)")
    ap.add_argument("--trials", type=int, help="trials per scene (default: execute.trials_per_scene)")
    ap.add_argument("--meshcat", action="store_true", help="keep the Meshcat recordings (off by default)")
    a = ap.parse_args(argv)
    split = lambda s: [x for x in s.split(",") if x] if s else None
    params = yaml.safe_load(pathlib.Path(a.params).read_text())
    out = subset(params, split(a.scenes), split(a.methods), a.trials, a.meshcat)
    pathlib.Path(a.out).write_text(yaml.safe_dump(out, sort_keys=False))
    print(f"wrote {a.out}: execute scenes {out['execute']['scenes']}, methods {out['execute']['methods']}, "
          f"{out['execute']['trials_per_scene']} trial(s) per scene")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
