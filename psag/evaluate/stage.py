"""Stage `evaluate`: the success checks on every execute trial, and Table I.

Items are the trials the profile defines (psag.execute.trials.trials_of on the `execute` section:
its scenes, trials per scene and methods), not whatever folders data/execute/ holds, so trials left
there by a larger profile's run are not counted. An item judges every method of execute.methods on
its trial's folder data/execute/<trial>/ (psag.evaluate.checks.judge on the outcome files of the
execute runner, psag/execute/runner.py) into data/evaluate/<trial>/verdicts.json. A trial or method
of the profile without its folder (or status.json) fails with cause `missing`; an outcome file that
is missing or malformed makes that method's verdict a failure with cause `invalid_outcome` and the
reader's message, so one bad method neither stops its trial nor the batch. The summary is Table I over all trials:
reports/metrics/evaluate.json, reports/evaluate/table1.md (with the paper's Table I beside it),
reports/evaluate/success.csv (the bars of `dvc plots`), success.png and failures.png.
"""
from __future__ import annotations

import csv
import dataclasses
import io
import json
import pathlib

from psag.contracts import read_json, write_json, write_text
from psag.evaluate.config import TASKS, EvaluateConfig
from psag.execute.config import ExecuteConfig
from psag.execute.trials import trials_of
from psag.stage import Item, ItemResult, Stage, StageError, Workspace

OUTCOME_FILES = ("status.json", "observables.parquet", "final_state.npz", "world.json")
MISSING = "missing"


def _trial_info(trial_json: pathlib.Path) -> dict:
    """trial.json's {trial, scene, task, seed, ...} (psag.execute.trials.trial_json); {} if unreadable."""
    try:
        d = json.loads(trial_json.read_text())
    except (OSError, json.JSONDecodeError):
        return {}
    if not isinstance(d, dict):
        return {}
    return {**d["trial"], **{k: v for k, v in d.items() if k != "trial"}} if isinstance(d.get("trial"), dict) else d


def _methods(trial_dir: pathlib.Path) -> list[str]:
    return sorted(p.parent.name for p in trial_dir.glob("*/status.json"))


def items(cfg: EvaluateConfig, ws: Workspace) -> list[Item]:
    execute = ws.config("execute", ExecuteConfig)
    trials, root = trials_of(execute), ws.data("execute")
    if not any((root / t.id / "trial.json").is_file() for t in trials):
        # here, not in `check`: the flow refuses an empty item list before the check runs
        raise StageError(f"evaluate: no trials in {root} of the {len(trials)} this profile defines "
                         f"({trials[0].id}, ...: no <trial>/trial.json); run the execute stage")
    bounds = dataclasses.asdict(cfg.bounds)
    out = []
    for t in trials:
        d = root / t.id
        present = (d / "trial.json").is_file()
        inputs = {"trial": d / "trial.json"} if present else {}
        for m in execute.methods:
            inputs.update({f"{m}/{f}": d / m / f for f in OUTCOME_FILES if (d / m / f).exists()})
        params = {"trial": {"id": t.id, "scene": t.scene, "task": t.task, "seed": t.seed}, "present": present,
                  "methods": list(execute.methods),
                  "bounds": {k: v for k, v in bounds.items() if k not in TASKS or k == t.task}}
        out.append(Item(id=t.id, params=params, inputs=inputs, out_dir=ws.data("evaluate") / t.id,
                        reports=ws.reports("evaluate")))
    return out


def missing(detail: str) -> dict:
    return {"success": False, "cause": MISSING, "numbers": {}, "detail": detail}


def judge_trial(cfg: EvaluateConfig, trial_dir: pathlib.Path, methods=None) -> dict:
    """Every method's verdict on one trial folder of the execute stage: of `methods` (those without a
    status.json fail as `missing`), or of every method folder it holds."""
    from psag.evaluate.checks import judge
    from psag.evaluate.outcome import OutcomeError

    trial_dir = pathlib.Path(trial_dir)
    read_json(trial_dir / "trial.json")                # a missing or malformed file is named here
    info = _trial_info(trial_dir / "trial.json")
    task = info.get("task")
    if task not in TASKS:
        raise StageError(f"{trial_dir / 'trial.json'}: task {task!r} is not one of {list(TASKS)}")
    methods = _methods(trial_dir) if methods is None else list(methods)
    if not methods:
        raise StageError(f"{trial_dir}: no method folder with a status.json")
    verdicts = {}
    for m in methods:
        if not (trial_dir / m / "status.json").is_file():
            verdicts[m] = missing(f"{trial_dir / m}: no status.json (the execute stage did not run {m!r} on this trial)")
            continue
        try:
            v = judge(task, trial_dir / m, cfg.bounds).to_json()
        except OutcomeError as exc:
            v = {"success": False, "cause": "invalid_outcome", "numbers": {}, "detail": str(exc)}
        verdicts[m] = v
    return {"trial": trial_dir.name, "task": task, "scene": info.get("scene"), "seed": info.get("seed"),
            "methods": verdicts}


def missing_trial(trial: dict, methods) -> dict:
    """The verdicts of a trial the profile defines but the execute stage did not write: each method `missing`."""
    why = f"data/execute/{trial['id']}: no trial.json (the execute stage did not write this trial)"
    return {"trial": trial["id"], "task": trial["task"], "scene": trial["scene"], "seed": trial["seed"],
            "methods": {m: missing(why) for m in methods}}


def run_item(cfg: EvaluateConfig, item: Item, inputs, out_dir: pathlib.Path) -> ItemResult:
    p = item.params
    if not p["present"]:
        result = missing_trial(p["trial"], p["methods"])
    else:
        result = judge_trial(cfg, pathlib.Path(inputs["trial"]).parent, p["methods"])
        if result["task"] != p["trial"]["task"]:
            raise StageError(f"{inputs['trial']}: task {result['task']!r}, but the profile's trial "
                             f"{p['trial']['id']!r} is of {p['trial']['task']!r}")
    path = write_json(pathlib.Path(out_dir) / "verdicts.json", result)
    ok = sum(v["success"] for v in result["methods"].values())
    return ItemResult({"verdicts": path}, {"methods": len(result["methods"]), "successes": ok})


def records_of(verdicts: list[dict]) -> list[dict]:
    return [{"trial": v["trial"], "task": v["task"], "method": m, "success": bool(x["success"]), "cause": x["cause"]}
            for v in verdicts for m, x in sorted(v["methods"].items())]


def write_tables(cfg: EvaluateConfig, verdicts: list[dict], reports: pathlib.Path) -> dict:
    """Table I over the verdicts into `reports` (table1.md, success.csv, the pictures); the metrics."""
    from psag.evaluate import figures, metrics, table

    t = table.build(records_of(verdicts), cfg.z)
    g = metrics.goals(t)
    write_text(reports / "table1.md", table.markdown(t, metrics.bounds_lines(cfg), metrics.comparison_lines(g)))
    rows = table.csv_rows(t)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]) if rows else ["label", "success_rate"], lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    write_text(reports / "success.csv", buf.getvalue())
    figures.success_bars(t, reports / "success.png")
    figures.failure_bars(t, reports / "failures.png")
    trials = {v["trial"]: {"task": v["task"], "scene": v["scene"], "seed": v["seed"],
                           "methods": v["methods"]} for v in verdicts}
    return metrics.summary(cfg, t, trials)


def summarize(cfg: EvaluateConfig, ws: Workspace, results) -> dict:
    verdicts = [read_json(r.artifacts["verdicts"]) for _, r in sorted(results.items())]
    return write_tables(cfg, verdicts, ws.reports("evaluate"))


STAGE = Stage(name="evaluate", config=EvaluateConfig, entry="psag.evaluate.stage", items=items, run_item=run_item,
              summarize=summarize)
