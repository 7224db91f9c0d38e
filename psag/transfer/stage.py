"""Stage `transfer`: PSAG-to-real transfer (paper Sec. III-C) on the ten novel-object test scenes.

Items are the test scenes (transfer.scenes). Each renders its robot cell's view (eight RGB-D
cameras and an AprilTag board, psag.corpus.cell), calibrates the cameras, fits the scene's
objects, retargets the PSAG of its task's demonstration video (data/<psag_source>/<video>/:
`graph` until the grounded PSAG of `ground` is used) onto them and writes the robot program:
data/transfer/<scene>/ (cell/, scene_model.json, program.parquet, program.json, metrics.json) and
reports/transfer/<scene>_scene.png, <scene>_path.png. A scene whose object is not found or whose
pose is unreachable fails alone: its metrics.json carries the error and no program is written; the
summary lists it among failed_scenes with the reason.
"""
from __future__ import annotations

import json
import pathlib
import time

from psag.corpus.scene import resolve_spec_path
from psag.shapes.config import library_dir
from psag.shapes.novelty import check_test_scene
from psag.determinism import pin
from psag.stage import Item, ItemResult, Stage, Workspace, require
from psag.transfer.config import TransferConfig
from psag.transfer.metrics import summarize_scenes



def _psag_dir(cfg: TransferConfig, ws: Workspace, task: str) -> pathlib.Path:
    return ws.data(cfg.psag_source) / cfg.videos[task]


def items(cfg: TransferConfig, ws: Workspace) -> list[Item]:
    from psag.corpus.scene import load_spec
    from psag.transfer.run import params_of

    out = []
    for scene in cfg.scenes:
        spec = load_spec(f"test/{scene}", scene)
        inputs = {"scene": resolve_spec_path(f"test/{scene}"), "psag": _psag_dir(cfg, ws, spec.task),
                  "shapes": library_dir(ws)}
        out.append(Item(id=scene, params=params_of(cfg, scene), inputs=inputs, out_dir=ws.data("transfer") / scene,
                        reports=ws.reports("transfer")))
    return out


def check(cfg: TransferConfig, ws: Workspace) -> None:
    require({"shape library": library_dir(ws) / "library.npz"}, "transfer", "(all)",
            "run the shapes stage of this profile")
    require({f"{cfg.psag_source} PSAGs": ws.data(cfg.psag_source)}, "transfer", "(all)",
            f"run the {cfg.psag_source} stage")


def run_item(cfg: TransferConfig, item: Item, inputs, out_dir: pathlib.Path) -> ItemResult:
    pin()   # open3d, torch and OpenCV pinned: two processes write the same bytes (psag/determinism.py)
    from psag.transfer.run import run_scene

    t0 = time.perf_counter()
    # the library must not hold this scene's objects: checked here, where it is used (psag.shapes.novelty)
    check_test_scene(inputs["shapes"], item.id, cfg.seed)
    reports = pathlib.Path(item.reports) if item.reports else pathlib.Path(out_dir)
    _, facts = run_scene(cfg, item.id, pathlib.Path(inputs["psag"]), pathlib.Path(inputs["shapes"]),
                         pathlib.Path(out_dir), reports)
    out_dir = pathlib.Path(out_dir)
    names = {"metrics": out_dir / "metrics.json", "program": out_dir / "program.parquet",
             "header": out_dir / "program.json", "scene_model": out_dir / "scene_model.json", "psag": out_dir / "psag",
             "cell": out_dir / "cell", "scene_png": reports / f"{item.id}_scene.png",
             "path_png": reports / f"{item.id}_path.png"}
    artifacts = {k: p for k, p in names.items() if p.exists()}
    return ItemResult(artifacts, {**facts, "seconds": round(time.perf_counter() - t0, 2)})


def summarize(cfg: TransferConfig, ws: Workspace, results) -> dict:
    per = {}
    for scene in cfg.scenes:
        p = ws.data("transfer") / scene / "metrics.json"
        per[scene] = json.loads(p.read_text()) if scene in results and p.is_file() else None
    return summarize_scenes(per)


STAGE = Stage(name="transfer", config=TransferConfig, entry="psag.transfer.stage", items=items, run_item=run_item,
              summarize=summarize, check=check)
