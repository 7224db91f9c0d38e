"""The graph stage builds its source and, beside it, the comparison source (the cost of perception)."""
import dataclasses

import pytest

from psag.graph import stage
from psag.graph.config import GraphConfig
from psag.stage import Workspace


def test_the_stage_builds_its_source_then_the_comparison_source():
    builds = GraphConfig(source="depth", compare_source="gt").builds()
    assert [(b.source, b.compare_source) for b in builds] == [("depth", "gt"), ("gt", "")]
    assert GraphConfig(source="gt", compare_source="").builds() == [GraphConfig(source="gt", compare_source="")]


def test_a_comparison_with_the_source_itself_is_refused():
    with pytest.raises(ValueError, match="compare_source"):
        GraphConfig(source="gt", compare_source="gt")


def test_what_else_is_built_leaves_a_build_cache_key_alone(tmp_path):
    cfg = GraphConfig(source="depth", compare_source="gt")
    alone = dataclasses.replace(cfg, compare_source="")
    assert stage.video_params(cfg, "v") == stage.video_params(alone, "v")
    assert stage.video_params(cfg, "v") != stage.video_params(dataclasses.replace(cfg, voxel_m=0.004), "v")
    # the depth build reads the depth stage's and perceive's folders, the ground-truth build the corpus
    # only (and both the shape library)
    params = tmp_path / "params.yaml"
    params.write_text("corpus: {videos: {v: {scene: cutting_avocado}}}\nshapes: {dir: data/shapes/x}\n")
    ws = Workspace(tmp_path, params)
    depth, gt = stage.items(cfg, ws)
    assert (depth.name, gt.name) == ("v@depth", "v@gt")
    assert {k: p.relative_to(tmp_path).as_posix() for k, p in depth.inputs.items()} == {
        "corpus": "data/corpus/v", "depth": "data/depth/v", "perceive": "data/perceive/v", "shapes": "data/shapes/x"}
    assert {k: p.relative_to(tmp_path).as_posix() for k, p in gt.inputs.items()} == {
        "corpus": "data/corpus/v", "shapes": "data/shapes/x"}
    assert (depth.out_dir, gt.out_dir) == (tmp_path / "data/graph/v", tmp_path / "data/graph_gt/v")
