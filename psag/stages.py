"""The stage registry, in pipeline order: stage name -> the module that defines its STAGE.

A new stage is one package (config.py, stage.py, its algorithm modules, figures.py, metrics.py), one
line here, its params.yaml section and its dvc.yaml entry (scripts/dvc_deps.py writes the code deps).
"""
from __future__ import annotations

import importlib

from psag.stage import Stage

PIPELINE: dict[str, str] = {
    "corpus": "psag.corpus.stage",
    "shapes": "psag.shapes.stage",       # helper stage of graph: shape library + encoder
    "vision": "psag.vision.stage",       # helper stage of perceive: the trained depth and instance networks
    "perceive": "psag.perception.stage",
    "depth": "psag.depth.stage",
    "graph": "psag.graph.stage",
    "ground": "psag.ground.stage",       # learning to simulate: the grounded PSAG
    "transfer": "psag.transfer.stage",   # PSAG-to-real transfer on the test scenes: the robot program
    "execute": "psag.execute.stage",     # every method's program on the robot (Drake + MPM), per trial
    "evaluate": "psag.evaluate.stage",   # the success checks on the robot trials: Table I
    "report": "psag.report.stage",       # reports/index.html over whatever the stages above wrote
}
# stages of the design still to be built (`psag stages` lists them as such)
PLANNED: tuple[str, ...] = ()


def available() -> list[str]:
    return list(PIPELINE)


def get(name: str) -> Stage:
    if name not in PIPELINE:
        if name in PLANNED:
            raise ValueError(f"stage {name!r} does not exist yet (existing: {', '.join(available())})")
        raise ValueError(f"unknown stage {name!r} (stages: {', '.join(list(PIPELINE) + list(PLANNED))})")
    stage = importlib.import_module(PIPELINE[name]).STAGE
    if stage.name != name:
        raise ValueError(f"{PIPELINE[name]}.STAGE is named {stage.name!r}, registered as {name!r}")
    return stage
