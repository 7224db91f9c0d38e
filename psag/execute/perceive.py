"""A trial's perception: the varied scene as the cell's cameras see it (the trial's camera seed sets
their mounting error and sensor noise), the cameras calibrated from the board's tags, the objects
fitted; the transfer stage's own functions, so every method sees what PSAG's program is made from.
Writes perception/cell (cell.zarr, and its ground truth apart) and perception/scene_model.json."""
from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

from psag.contracts import write_json
from psag.corpus.cell import CellView, render_cell, write_cell
from psag.corpus.scene import SceneSpec
from psag.transfer.config import TransferConfig


@dataclass
class Perception:
    view: CellView
    poses: dict                    # camera -> calibrated pose (psag.transfer.calibration)
    problems: list
    model: object                  # psag.transfer.scene_model.SceneModel (cell frame)


def perceive(spec: SceneSpec, transfer: TransferConfig, camera_seed: int, retriever, out_dir: pathlib.Path) -> Perception:
    from psag.transfer.run import model_json, scene_model_of

    out_dir = pathlib.Path(out_dir)
    cell = dataclasses.replace(transfer.cell, seed=int(camera_seed))
    write_cell(render_cell(spec, cell, transfer.seed), out_dir / "cell")
    view = CellView(out_dir / "cell")
    poses, problems, model = scene_model_of(view, retriever, transfer)
    write_json(out_dir / "scene_model.json", {**model_json(model), "cameras_calibrated": len(poses),
                                              "calibration_problems": problems})
    return Perception(view, poses, problems, model)
