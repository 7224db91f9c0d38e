"""The graph stage builds its source and, beside it, the comparison source (the cost of perception)."""
import dataclasses
import pathlib

import pytest

from psag.graph import stage
from psag.graph.config import GraphConfig


def test_the_stage_builds_its_source_then_the_comparison_source():
    builds = GraphConfig(source="depth", compare_source="gt").builds()
    assert [(b.source, b.compare_source) for b in builds] == [("depth", "gt"), ("gt", "")]
    assert GraphConfig(source="gt", compare_source="").builds() == [GraphConfig(source="gt", compare_source="")]


def test_a_comparison_with_the_source_itself_is_refused():
    with pytest.raises(ValueError, match="compare_source"):
        GraphConfig(source="gt", compare_source="gt")


def test_what_else_is_built_leaves_a_build_cache_key_alone():
    cfg = GraphConfig(source="depth", compare_source="gt")
    alone = dataclasses.replace(cfg, compare_source="")
    assert stage.video_params(cfg, "v") == stage.video_params(alone, "v")
    assert stage.video_params(cfg, "v") != stage.video_params(dataclasses.replace(cfg, voxel_m=0.004), "v")
    # the depth build reads the depth stage's and perceive's folders, the ground-truth build the corpus only
    assert len(stage.input_dirs(cfg, pathlib.Path("/r"), "v")) == 3
    assert [p.as_posix() for p in stage.input_dirs(cfg.builds()[1], pathlib.Path("/r"), "v")] == ["/r/data/corpus/v"]
