"""dvc.yaml and the flows agree: what changes a video's cache key is what DVC tracks for the stage."""
import pathlib
import subprocess
import sys

import pytest
import yaml


ROOT = pathlib.Path(__file__).resolve().parents[2]


def stage(name):
    return yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"][name]


def test_corpus_stage_runs_through_the_cli():
    assert stage("corpus")["cmd"].split()[1:4] == ["run", "corpus", "--profile"]


RUN_STAGES = [n for n, spec in yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"].items()
              if spec["cmd"].split()[1:3] == ["run", n]]


@pytest.mark.parametrize("name", RUN_STAGES)
def test_no_stage_depends_on_the_flows_of_other_stages(name):
    """Editing another stage's code leaves this stage up to date (the closure test checks the rest)."""
    deps = set(stage(name)["deps"])
    others = {f"flows/{o}.py" for o in RUN_STAGES if o != name}
    assert "flows" not in deps and not deps & others, deps & others


def test_corpus_stage_tracks_its_section_and_every_profile_entry():
    spec = stage("corpus")
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    expected = {"profile", "corpus"} | {f"profiles.{p}.corpus" for p in params["profiles"]}
    assert expected <= set(spec["params"])


def test_per_video_outputs_persist_and_metrics_are_in_git():
    spec = stage("corpus")
    outs = {k: v for o in spec["outs"] for k, v in o.items()}
    assert outs["data/corpus"]["persist"] is True
    metrics = {k: v for m in spec["metrics"] for k, v in m.items()}
    assert metrics["reports/metrics/corpus.json"]["cache"] is False
    plots = {k: v for p in spec["plots"] for k, v in p.items()}
    assert all(v["persist"] and v["cache"] is False for v in plots.values())


def test_dvc_ignores_temporaries_of_atomic_writes():
    import fnmatch

    from psag.contracts.atomic import _temp_sibling
    patterns = [line.strip() for line in (ROOT / ".dvcignore").read_text().splitlines()
                if line.strip() and not line.startswith("#")]
    tmp = _temp_sibling(pathlib.Path("data/corpus/v/gt.zarr")).name
    assert any(fnmatch.fnmatch(tmp, p) for p in patterns), tmp
    assert not any(fnmatch.fnmatch("gt.zarr", p) for p in patterns)
