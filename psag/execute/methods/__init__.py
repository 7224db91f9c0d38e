"""The methods that turn one demonstration video and one trial's perception into a robot program.

`METHODS[name](ctx) -> MethodProgram`: PSAG (ours, psag.py) and its ablations, and the four baselines
of the paper's Table I: YODO (yodo.py), trajectory following (tf.py), IRL (irl.py), Interaction
Warping (iw.py). Every method sees only the video's PSAGs (`demo_psag`, `demo_graph`) and the
trial's perception (`view`, `poses`, `model`): never a ground truth. A method that cannot make a
program raises MethodError; the runner records it as the failure "no_program: <message>".
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np


class MethodError(ValueError):
    """The method cannot make a program for this trial (the message says why)."""


@dataclass(frozen=True)
class MethodContext:
    task: str
    scene: str
    trial_id: str
    view: Any                  # psag.corpus.cell.CellView of the trial (estimation: never .ground_truth())
    poses: dict                # calibrated cameras (psag.transfer.calibration)
    model: Any                 # psag.transfer.scene_model.SceneModel: the trial's fitted objects (cell frame)
    retriever: Any             # psag.graph.retrieval.Retriever (its .points: the shape library's points)
    demo_psag: Path            # the grounded PSAG of the task's video where there is one (execute.psag_source)
    demo_graph: Path           # the ungrounded PSAG of the same video (the baselines')
    shapes: Path               # the shape library folder
    transfer: Any              # psag.transfer.config.TransferConfig
    params: Mapping            # the method's slice of execute.methods_params[<name>]
    work_dir: Path             # this method's scratch and outputs inside the trial folder


@dataclass(frozen=True)
class MethodProgram:
    program: Any                          # psag.transfer.program.Program (world = cell frame)
    control: str                          # "hybrid" (Eq. 2 with k2 from params) or "position" (k2 = 0)
    contact_normal: np.ndarray | None     # (S,3) unit, world, per step of the tool arm; None: no force control
    contact_expected: np.ndarray          # (S,) bool: steps where the plan has the tool in contact
    notes: dict                           # JSON-able facts (what it was built from, residuals, seconds)

    def __post_init__(self):
        if self.control not in ("hybrid", "position"):
            raise ValueError(f"control must be 'hybrid' or 'position', got {self.control!r}")
        if self.control == "hybrid" and self.contact_normal is None:
            raise ValueError("a hybrid program needs its contact normals")


from psag.execute.methods import irl, iw, psag, tf, yodo  # noqa: E402  (the registry's programs)

METHODS: dict[str, Callable[[MethodContext], MethodProgram]] = {
    "psag": psag.program,
    "psag_no_contact": psag.no_contact,
    "psag_no_ref": psag.no_ref,
    "psag_no_force": psag.no_force,
    "yodo": yodo.program,
    "tf": tf.program,
    "irl": irl.program,
    "iw": iw.program,
}
