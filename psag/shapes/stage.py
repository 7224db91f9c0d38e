"""Helper stage `shapes` of graph: the procedural shape library and its trained encoder.

One item ("library") writes shapes.dir (data/shapes/<profile>/); its key holds the library and
encoder settings and the repository's scene specs (demonstrations and test scenes), whose objects no
library shape may copy. The corpus's entries (which videos, their seeds) are no input: a video's key
never retrains the encoder, and the stages that use the library check the objects they see against
it (psag.shapes.novelty). The graph stage reads the folder and fails fast when it is missing ("run the
shapes stage first").
"""
from __future__ import annotations

import json
import pathlib

from psag.config import to_plain
from psag.shapes.config import ShapesConfig
from psag.shapes.novelty import reference_specs
from psag.stage import Item, ItemResult, Stage, Workspace


def items(cfg: ShapesConfig, ws: Workspace) -> list[Item]:
    params = {"library": to_plain(cfg.library), "encoder": to_plain(cfg.encoder)}
    return [Item(id="library", params=params, inputs=reference_specs(), out_dir=ws.root / cfg.dir)]


def run_item(cfg: ShapesConfig, item: Item, inputs, out_dir: pathlib.Path) -> ItemResult:
    from psag.shapes.train import train
    return train(cfg, dict(inputs), out_dir)


def summary(cfg: ShapesConfig, ws: Workspace, results) -> dict:
    r = results["library"]
    return json.loads(pathlib.Path(r.artifacts["summary"]).read_text())


STAGE = Stage(name="shapes", config=ShapesConfig, entry=__name__, items=items, run_item=run_item, summarize=summary)
