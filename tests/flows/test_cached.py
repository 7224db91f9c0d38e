"""The cached per-item task, driven by a small real stage: each item hashes its input and params.

Checks: a second run is all cached; changing one item's input or params recomputes that item only;
a deleted or altered artifact recomputes; a change of the stage's code recomputes all; a failing
item does not stop the others.
"""
import hashlib
import json
import pathlib

import pytest
from prefect import flow

from flows.cached import map_items
from flows.hashing import code_version
from psag.stage import Item, ItemResult

pytestmark = pytest.mark.usefixtures("prefect_server")



def expected_digest(params, input_bytes):
    return hashlib.sha256(json.dumps(params, sort_keys=True).encode() + input_bytes).hexdigest()


class HashStage:
    """Writes out_dir/digest.txt = sha256(params, input bytes); fails for items whose params say so."""

    def __init__(self, items_by_id):
        self.items = items_by_id
        self.calls = []

    def __call__(self, item, out_dir):
        self.calls.append(item.id)
        if item.params.get("fail"):
            raise ValueError(f"video {item.id}: scene spec names an unknown material")
        data = b"".join(pathlib.Path(p).read_bytes() for p in item.inputs.values())
        out = out_dir / "digest.txt"
        out.write_text(expected_digest(item.params, data))
        return ItemResult({"digest": out})


@pytest.fixture
def workspace(tmp_path):
    root = tmp_path / "repo"
    (root / "stagecode").mkdir(parents=True)
    (root / "stagecode" / "stage.py").write_text("SCALE = 1\n")
    (root / "inputs").mkdir()
    for name in "abc":
        (root / "inputs" / f"{name}.txt").write_text(f"frames of {name}")
    return root


def make_items(root, params=None):
    params = params or {}
    return [Item(id=n, params=params.get(n, {"n": i}), out_dir=root / "out" / n,
                 inputs={"frames": root / "inputs" / f"{n}.txt"}) for i, n in enumerate("abc")]


def run(root, items):
    stage = HashStage({i.id: i for i in items})

    @flow(name="hash-stage")
    def hash_flow():
        return map_items("hash", items, stage, code_version(["stagecode"], root), root=root, show_progress=False)

    return hash_flow(), stage.calls


def test_second_run_is_cached(workspace):
    items = make_items(workspace)
    first, calls = run(workspace, items)
    assert calls == ["a", "b", "c"] and first.cached == [] and not first.failed
    for item in items:
        got = pathlib.Path(first.results[item.id].artifacts["digest"]).read_text()
        assert got == expected_digest(item.params, pathlib.Path(item.inputs["frames"]).read_bytes())
    second, calls = run(workspace, items)
    assert calls == [] and second.cached == ["a", "b", "c"]
    assert second.results == first.results
    # the cached record stores paths relative to the repository root
    record = json.loads(next((workspace / ".prefect" / "results").iterdir()).read_text())
    assert "out/" in json.dumps(record) and str(workspace) not in json.dumps(record.get("result", ""))


def test_changing_one_input_or_param_recomputes_that_item_only(workspace):
    run(workspace, make_items(workspace))
    (workspace / "inputs" / "b.txt").write_text("new frames of b")
    outcome, calls = run(workspace, make_items(workspace))
    assert calls == ["b"] and outcome.cached == ["a", "c"]
    assert pathlib.Path(outcome.results["b"].artifacts["digest"]).read_text() == expected_digest(
        {"n": 1}, b"new frames of b")
    outcome, calls = run(workspace, make_items(workspace, {"c": {"n": 2, "viscosity": 0.5}}))
    assert calls == ["c"] and outcome.cached == ["a", "b"]


def test_adding_one_item_computes_that_item_only(workspace):
    run(workspace, make_items(workspace))
    (workspace / "inputs" / "d.txt").write_text("frames of my own video")
    added = Item(id="d", params={"n": 9}, out_dir=workspace / "out" / "d", inputs={"frames": workspace / "inputs" / "d.txt"})
    outcome, calls = run(workspace, make_items(workspace) + [added])
    assert calls == ["d"] and outcome.cached == ["a", "b", "c"]
    assert pathlib.Path(outcome.results["d"].artifacts["digest"]).read_text() == expected_digest(
        {"n": 9}, b"frames of my own video")


def test_missing_or_altered_artifact_recomputes(workspace):
    items = make_items(workspace)
    first, _ = run(workspace, items)
    pathlib.Path(first.results["a"].artifacts["digest"]).unlink()
    pathlib.Path(first.results["c"].artifacts["digest"]).write_text("edited by hand")
    outcome, calls = run(workspace, items)
    assert calls == ["a", "c"] and outcome.cached == ["b"]
    assert "missing" in outcome.recomputed["a"] and "altered" in outcome.recomputed["c"]
    for item in items:
        assert pathlib.Path(outcome.results[item.id].artifacts["digest"]).read_text() == expected_digest(
            item.params, pathlib.Path(item.inputs["frames"]).read_bytes())
    # the recomputed results replaced the stale records: next run is all cached again
    _, calls = run(workspace, items)
    assert calls == []


def test_damaged_cache_record_recomputes(workspace):
    run(workspace, make_items(workspace))
    records = sorted((workspace / ".prefect" / "results").iterdir())
    damaged = next(r for r in records if "-b-" in r.name)
    damaged.write_text('{"metadata": {"storage_key"')  # cut short, as by a full disk
    outcome, calls = run(workspace, make_items(workspace))
    # a record that cannot be parsed counts as absent: that item runs again, the others are cached
    assert calls == ["b"] and outcome.cached == ["a", "c"]
    _, calls = run(workspace, make_items(workspace))
    assert calls == []  # and the damaged record was replaced by a good one


def test_stage_code_change_recomputes_everything(workspace):
    run(workspace, make_items(workspace))
    (workspace / "stagecode" / "helper.py").write_text("def helper(): return 2\n")
    _, calls = run(workspace, make_items(workspace))
    assert calls == ["a", "b", "c"]


def test_failing_item_does_not_stop_the_batch(workspace):
    items = make_items(workspace, {"a": {"fail": True}})
    outcome, calls = run(workspace, items)
    assert calls == ["a", "b", "c"]
    assert set(outcome.results) == {"b", "c"}
    assert "video a: scene spec names an unknown material" in outcome.failed["a"]
    assert "1 failed" in outcome.summary()
    (workspace / "inputs" / "d.txt").unlink(missing_ok=True)
    missing = [Item(id="d", params={}, out_dir=workspace / "out" / "d", inputs={"frames": workspace / "inputs" / "d.txt"})]
    outcome, calls = run(workspace, missing + items[1:])
    assert calls == [] and "missing input frames" in outcome.failed["d"] and "d.txt" in outcome.failed["d"]
    assert outcome.cached == ["b", "c"]


def test_another_workspace_never_reuses_these_records(workspace, tmp_path):
    """Same keys, other checkout, same process: its records live in its own storage only."""
    run(workspace, make_items(workspace))
    other = tmp_path / "clone"
    import shutil
    shutil.copytree(workspace / "stagecode", other / "stagecode")
    shutil.copytree(workspace / "inputs", other / "inputs")
    outcome, calls = run(other, make_items(other))
    assert calls == ["a", "b", "c"] and outcome.cached == []
    assert all(pathlib.Path(r.artifacts["digest"]).is_relative_to(other) for r in outcome.results.values())


def test_an_item_is_swapped_in_whole_and_a_failure_keeps_the_last_good_folder(workspace):
    items = make_items(workspace)
    first, _ = run(workspace, items)
    (workspace / "out" / "a" / "left_by_an_old_version.txt").write_text("stale")
    good = (workspace / "out" / "b" / "digest.txt").read_bytes()
    # a: recomputed into a fresh folder (the old file is gone); b: fails, its last good folder stays
    outcome, calls = run(workspace, make_items(workspace, {"a": {"n": 5}, "b": {"fail": True}}))
    assert calls == ["a", "b"] and sorted(p.name for p in (workspace / "out" / "a").iterdir()) == ["digest.txt"]
    assert (workspace / "out" / "b" / "digest.txt").read_bytes() == good and "b" in outcome.failed
    assert sorted(p.name for p in (workspace / "out").iterdir()) == ["a", "b", "c"]  # no staging folder left


def test_a_staging_folder_left_by_a_killed_run_is_removed(workspace):
    from psag.contracts.atomic import _temp_sibling
    items = make_items(workspace)
    run(workspace, items)
    dead = _temp_sibling(workspace / "out" / "a").name.replace(f"-{__import__('os').getpid()}-", "-999999999-")
    (workspace / "out" / dead).mkdir()
    (workspace / "out" / dead / "digest.txt").write_text("half written")
    _, calls = run(workspace, items)
    assert calls == [] and sorted(p.name for p in (workspace / "out").iterdir()) == ["a", "b", "c"]


def test_task_runs_are_named_after_stage_item_and_build(workspace):
    item = Item(id="a", params={"n": 0}, out_dir=workspace / "out" / "a_gt", inputs={}, build="gt")
    outcome, calls = run(workspace, [item])
    assert item.name == "a@gt" and list(outcome.results) == ["a@gt"]
    assert "hash:a@gt: computed" in outcome.summary()
