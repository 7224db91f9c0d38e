"""Stage `execute`: each method's robot program run on every trial of the test scenes (paper Table I).

Items are the trials (execute.scenes x execute.trials_per_scene, psag.execute.trials). Each renders
the varied scene in the robot cell with the trial's camera seed, calibrates and fits it once
(psag.execute.perceive), then every method of execute.methods (psag.execute.methods.METHODS) makes
its program from the same demonstration video and the same perception, and the runner executes it
on the Drake dual-arm station co-simulated with the trial's MPM world (psag.execute.runner).
Writes data/execute/<trial>/: trial.json, perception/, <method>/ (status.json, rollout.parquet,
observables.parquet, final_state.npz, world.json, program/, meshcat.html) and the pictures
reports/execute/<trial>_<method>.png. A method that fails on a trial is recorded there, with its cause.
"""
from __future__ import annotations

import dataclasses
import logging
import pathlib
import time

from psag.config import from_mapping, to_plain
from psag.contracts import write_json
from psag.corpus.scene import load_spec, resolve_spec_path
from psag.execute.config import ExecuteConfig
from psag.execute.metrics import read_statuses, summarize_trials
from psag.execute.trials import Trial, Variation, trial_json, trials_of, varied_spec
from psag.shapes.config import library_dir
from psag.shapes.novelty import check_test_scene
from psag.determinism import pin
from psag.stage import Item, ItemResult, Stage, Workspace, require
from psag.transfer.config import TransferConfig

log = logging.getLogger(__name__)



def items(cfg: ExecuteConfig, ws: Workspace) -> list[Item]:
    transfer = ws.config("transfer", TransferConfig)
    plain = to_plain(cfg)
    for k in ("scenes", "trials_per_scene"):
        plain.pop(k)
    out = []
    for trial in trials_of(cfg):
        video = transfer.videos[trial.task]
        inputs = {"scene": resolve_spec_path(f"test/{trial.scene}"), "demo_graph": ws.data("graph") / video,
                  "shapes": library_dir(ws)}
        # a video the ground stage could not ground fails the PSAG methods of its trials, not the baselines
        if (ws.data(cfg.psag_source) / video).is_dir():
            inputs["demo_psag"] = ws.data(cfg.psag_source) / video
        params = {"trial": dataclasses.asdict(trial), "execute": plain, "transfer": to_plain(transfer)}
        out.append(Item(id=trial.id, params=params, inputs=inputs, out_dir=ws.data("execute") / trial.id,
                        reports=ws.reports("execute")))
    return out


def check(cfg: ExecuteConfig, ws: Workspace) -> None:
    require({"shape library": library_dir(ws) / "library.npz"}, "execute", "(all)", "run the shapes stage of this profile")
    require({f"{cfg.psag_source} PSAGs": ws.data(cfg.psag_source), "graph PSAGs": ws.data("graph")}, "execute", "(all)",
            f"run the {cfg.psag_source} and graph stages")


def trial_of(params: dict) -> Trial:
    t = dict(params)
    v = dict(t.pop("variation"))
    v["shift_m"] = tuple(v["shift_m"])
    return Trial(**t, variation=Variation(**v))


def _demo_psag(cfg: ExecuteConfig, inputs) -> pathlib.Path:
    """The grounded PSAG, or where it would be (data/<psag_source>/<video>, beside data/graph/<video>)."""
    graph = pathlib.Path(inputs["demo_graph"])
    return pathlib.Path(inputs["demo_psag"]) if "demo_psag" in inputs else graph.parent.parent / cfg.psag_source / graph.name


def run_item(cfg: ExecuteConfig, item: Item, inputs, out_dir: pathlib.Path) -> ItemResult:
    pin()   # open3d, torch and OpenCV pinned: two processes write the same bytes (psag/determinism.py)
    from psag.execute.methods import METHODS, MethodContext
    from psag.execute.perceive import perceive
    from psag.execute.runner import _status, run_method
    from psag.graph.retrieval import Retriever
    from psag.transfer.errors import TransferError

    t0 = time.perf_counter()
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    transfer = from_mapping(TransferConfig, item.params["transfer"], "transfer")
    trial = trial_of(item.params["trial"])
    # the library must not hold the scene's objects (a trial moves them, their shapes stay): psag.shapes.novelty
    check_test_scene(inputs["shapes"], trial.scene, transfer.seed)
    spec = varied_spec(load_spec(f"test/{trial.scene}", trial.scene), trial.variation)
    write_json(out_dir / "trial.json", trial_json(trial, spec))
    retriever = Retriever.load(pathlib.Path(inputs["shapes"]))
    facts: dict = {"methods": {}}
    try:
        seen = perceive(spec, transfer, trial.variation.camera_seed, retriever, out_dir / "perception")
    except TransferError as exc:       # no camera calibrated, no table: no method gets a program
        seen = None
        log.warning("%s: perception failed: %s", trial.id, exc)
        facts["perception_error"] = str(exc)
    facts["perceive_s"] = round(time.perf_counter() - t0, 2)
    for name in cfg.methods:
        mdir = out_dir / name
        mdir.mkdir(parents=True, exist_ok=True)
        if seen is None or name not in METHODS:
            cause = (f"no_program: perception failed: {facts['perception_error']}" if seen is None
                     else f"no_program: no method {name!r} in psag.execute.methods.METHODS")
            facts["methods"][name] = {"status": _status(mdir, name, trial.id, "no_program", cause)["status"]}
            continue
        ctx = MethodContext(task=trial.task, scene=trial.scene, trial_id=trial.id, view=seen.view, poses=seen.poses,
                            model=seen.model, retriever=retriever, demo_psag=_demo_psag(cfg, inputs),
                            demo_graph=pathlib.Path(inputs["demo_graph"]), shapes=pathlib.Path(inputs["shapes"]),
                            transfer=transfer, params=dict(cfg.methods_params.get(name, {})), work_dir=mdir / "work")
        status, f = run_method(name, METHODS[name], ctx, trial, spec, cfg, transfer, mdir, item.reports)
        facts["methods"][name] = {"status": status["status"], **f}
    artifacts = {"trial": out_dir / "trial.json", **{m: out_dir / m for m in cfg.methods}}
    if seen is not None:
        artifacts["perception"] = out_dir / "perception"
    return ItemResult(artifacts, {**facts, "seconds": round(time.perf_counter() - t0, 2)})


def summarize(cfg: ExecuteConfig, ws: Workspace, results) -> dict:
    from psag.execute.figures import status_chart

    per, tasks = {}, {}
    for trial in trials_of(cfg):
        d = ws.data("execute") / trial.id
        if trial.id in results and d.is_dir():
            per[trial.id], tasks[trial.id] = read_statuses(d), trial.task
    summary = summarize_trials(per, tasks)
    if per:
        status_chart({m: v["statuses"] for m, v in summary["methods"].items()}, ws.reports("execute") / "statuses.png")
    return summary


STAGE = Stage(name="execute", config=ExecuteConfig, entry="psag.execute.stage", items=items, run_item=run_item,
              summarize=summarize, check=check)
