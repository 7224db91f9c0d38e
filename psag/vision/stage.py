"""Helper stage `vision` of perceive: the randomised training set and the two trained networks.

One item ("models") writes vision.dir (data/vision/<profile>/): depth.pt, seg.pt, summary.json.
Its key holds the dataset, network and training settings and the corpus scene specs (the five
demonstrations' and the test scenes') that no training scene may copy. The `learned` perceive
backend loads the folder and fails, naming it, when it is missing ("run `psag run vision`").
"""
from __future__ import annotations

import json
import pathlib

from psag.config import to_plain
from psag.corpus.reader import corpus_config
from psag.corpus.scene import SCENES_DIR, spec_path
from psag.stage import Item, ItemResult, Stage, Workspace
from psag.vision.config import VisionConfig


def reference_specs(ws: Workspace) -> dict[str, pathlib.Path]:
    """The corpus's scene specs: its videos' and every test scene's, by name."""
    specs = {f"scene:{v}": spec_path(c.scene) for v, c in sorted(corpus_config(ws).videos.items())}
    specs.update({f"test:{p.stem}": p for p in sorted((SCENES_DIR / "test").glob("*.yaml"))})
    return specs


def items(cfg: VisionConfig, ws: Workspace) -> list[Item]:
    params = {k: to_plain(getattr(cfg, k)) for k in ("dataset", "nets", "train", "group")}
    return [Item(id="models", params=params, inputs=reference_specs(ws), out_dir=ws.root / cfg.dir,
                 reports=ws.reports("vision"))]


def run_item(cfg: VisionConfig, item: Item, inputs, out_dir: pathlib.Path) -> ItemResult:
    from psag.vision.train import train
    return train(cfg, dict(inputs), out_dir, item.reports)


def summary(cfg: VisionConfig, ws: Workspace, results) -> dict:
    r = results["models"]
    # results only: the render and training seconds are the run's facts (reports/bench/timings/vision.json)
    return {**json.loads(pathlib.Path(r.artifacts["summary"]).read_text()),
            **{k: r.facts[k] for k in ("threads",) if k in r.facts}}


STAGE = Stage(name="vision", config=VisionConfig, entry=__name__, items=items, run_item=run_item, summarize=summary)
