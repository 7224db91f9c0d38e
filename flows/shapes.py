"""Helper stage `shapes` of `graph`: the procedural shape library and its trained encoder (data/shapes).

One cached item ("library"), keyed by the library and encoder settings, the corpus entries it must
differ from, and the code; the graph flow calls `ensure_shapes` first, so `psag run graph` works
without DVC. Run alone: `.venv/bin/python -m flows.shapes --profile ci` (the DVC stage does this).
"""
from __future__ import annotations

import argparse
import functools
import pathlib
import sys

from . import prefect_env  # noqa: F401  (before prefect)
from prefect import flow

from psag.config import load_config
from psag.contracts import write_json

from .cached import Item, StageFailed, map_items
from .stage_io import stage_code_files, metrics_path, workspace

STAGE = "shapes"


def _train(cfg, corpus_cfg, _item: str, out_dir: pathlib.Path) -> dict[str, str]:
    from psag.shapes.train import train
    return train(cfg, corpus_cfg.videos, out_dir)


def ensure_shapes(cfg, corpus_cfg, base: pathlib.Path) -> dict[str, str]:
    """The helper stage's artifacts, trained now unless a cached, unaltered copy exists."""
    from psag.graph.stage import shapes_params

    from psag.corpus.scene import resolve_spec_path

    # the corpus scene specs are read (the library must differ from their objects): inputs
    specs = tuple(sorted({resolve_spec_path(v.scene) for v in corpus_cfg.videos.values()}))
    item = Item(id="library", params=shapes_params(cfg, corpus_cfg), out_dir=base / cfg.shapes_dir, inputs=specs)
    outcome = map_items(STAGE, [item], functools.partial(_train, cfg, corpus_cfg), stage_code_files(STAGE), root=base)
    if outcome.failed:
        raise StageFailed(STAGE, outcome.failed)
    paths = outcome.results["library"]
    import json
    write_json(metrics_path(base, STAGE), json.loads(pathlib.Path(paths["summary"]).read_text()))
    return paths


@flow(name="shapes", persist_result=False)
def stage_flow(profile: str | None = None, params_path: str = "params.yaml", root: str | None = None) -> dict:
    from psag.corpus.config import CorpusConfig
    from psag.graph.config import GraphConfig

    base = workspace(root)
    cfg = load_config("graph", GraphConfig, params_path, profile)
    corpus_cfg = load_config("corpus", CorpusConfig, params_path, profile)
    return ensure_shapes(cfg, corpus_cfg, base)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flows.shapes", description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default=None)
    ap.add_argument("--params", default="params.yaml")
    args = ap.parse_args(argv)
    state = stage_flow(profile=args.profile, params_path=args.params, return_state=True)
    if not state.is_completed():
        print(state.result(raise_on_failure=False), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
