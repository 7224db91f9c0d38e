"""Helper stage `shapes` of graph: the procedural shape library and its trained encoder.

One item ("library") writes shapes.dir (data/shapes/<profile>/); its key holds the library and
encoder settings and the corpus entries and scene specs it must differ from. The graph stage reads
the folder and fails fast when it is missing ("run the shapes stage first").
"""
from __future__ import annotations

import json
import pathlib

from psag.config import from_mapping, to_plain
from psag.corpus.config import CorpusConfig, VideoConfig
from psag.corpus.reader import corpus_config
from psag.corpus.scene import spec_path
from psag.shapes.config import ShapesConfig
from psag.stage import Item, ItemResult, Stage, Workspace


def items(cfg: ShapesConfig, ws: Workspace) -> list[Item]:
    corpus: CorpusConfig = corpus_config(ws)
    # the library must differ from the corpus objects: their scene specs are read, so they are inputs
    specs = {f"scene:{v}": spec_path(c.scene) for v, c in sorted(corpus.videos.items())}
    params = {"library": to_plain(cfg.library), "encoder": to_plain(cfg.encoder),
              "corpus_videos": to_plain(corpus.videos)}
    return [Item(id="library", params=params, inputs=specs, out_dir=ws.root / cfg.dir)]


def run_item(cfg: ShapesConfig, item: Item, inputs, out_dir: pathlib.Path) -> ItemResult:
    from psag.shapes.train import train
    videos = {v: from_mapping(VideoConfig, c, f"corpus.videos.{v}") for v, c in item.params["corpus_videos"].items()}
    return train(cfg, videos, out_dir)


def summary(cfg: ShapesConfig, ws: Workspace, results) -> dict:
    r = results["library"]
    return json.loads(pathlib.Path(r.artifacts["summary"]).read_text())


STAGE = Stage(name="shapes", config=ShapesConfig, entry=__name__, items=items, run_item=run_item, summarize=summary)
