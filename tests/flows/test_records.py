"""A planted cache record never runs code: it is refused, read by plain JSON only, and the item recomputes.

The marker file stands in for `os.system(...)`: each payload below would create it if deserialised
by the serializer the record names (pickle) or by Prefect's JSON decoder (`__exc_type__`).
"""
import json
import pathlib
import pickle

import pytest
from prefect import flow

from flows.cached import map_items
from flows.hashing import code_version
from flows.records import JSON_SERIALIZER, RecordRefused, read_record
from psag.stage import Item, ItemResult

pytestmark = pytest.mark.usefixtures("prefect_server")


class Touch:
    """Unpickling this calls pathlib.Path(marker).touch(): code named by the data."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (pathlib.Path.touch, (pathlib.Path(self.marker),))


def run(root):
    calls = []

    def stage(item, out_dir):
        calls.append(item.id)
        out = out_dir / "out.txt"
        out.write_text(f"result of {item.id}")
        return ItemResult({"out": out})

    items = [Item(id=n, params={"n": i}, inputs={}, out_dir=root / "out" / n) for i, n in enumerate("ab")]

    @flow(name="record-stage")
    def record_flow():
        return map_items("rec", items, stage, code_version(["code"], root), root=root, show_progress=False)

    return record_flow(), calls


@pytest.fixture
def workspace(tmp_path):
    (tmp_path / "code").mkdir()
    (tmp_path / "code" / "stage.py").write_text("X = 1\n")
    return tmp_path


def record_of(root, item):
    return next(p for p in (root / ".prefect" / "results").iterdir() if f"-{item}-" in p.name)


def pickle_record(path, marker):
    import base64
    import cloudpickle  # what Prefect's pickle serializer uses
    meta = {"storage_key": str(path), "expiration": None, "prefect_version": "3.9.1", "storage_block_id": None,
            "serializer": {"type": "pickle", "picklelib": "cloudpickle", "picklelib_version": None}}
    data = base64.encodebytes(cloudpickle.dumps(Touch(marker))).decode()
    return json.dumps({"metadata": meta, "result": data})


def exc_type_record(path, marker):
    meta = {"storage_key": str(path), "expiration": None, "prefect_version": "3.9.1", "storage_block_id": None,
            "serializer": JSON_SERIALIZER}
    payload = {"item": "a", "artifacts": {}, "digests": {},
               "facts": {"x": {"__exc_type__": "pathlib.Path.touch", "message": str(marker)}}}
    return json.dumps({"metadata": meta, "result": json.dumps(payload)})


@pytest.mark.parametrize("plant", [pickle_record, exc_type_record])
def test_planted_record_is_refused_and_the_item_recomputes(workspace, plant):
    first, calls = run(workspace)
    assert calls == ["a", "b"] and not first.failed
    marker = workspace / "code-ran"
    record = record_of(workspace, "a")
    record.write_text(plant(record, marker))
    outcome, calls = run(workspace)
    assert not marker.exists(), "the planted record's code ran"
    assert calls == ["a"] and outcome.cached == ["b"]
    assert "refused" in outcome.recomputed["a"] and str(record) in outcome.recomputed["a"]
    assert pathlib.Path(outcome.results["a"].artifacts["out"]).read_text() == "result of a"
    # the recompute overwrote the planted file with a good record: the next run is all cached
    assert read_record(record)["item"] == "a"
    _, calls = run(workspace)
    assert calls == []


def test_a_record_the_task_wrote_reads_back_and_foreign_ones_are_named(workspace):
    from prefect.serializers import JSONSerializer
    assert JSONSerializer().model_dump(mode="json") == JSON_SERIALIZER
    run(workspace)
    record = record_of(workspace, "b")
    got = read_record(record)
    assert got["item"] == "b" and got["artifacts"] == {"out": "out/b/out.txt"}
    good = json.loads(record.read_text())
    for edit, words in [
        (lambda r: r["metadata"]["serializer"].update(object_decoder="os.system"), "serializer 'json'"),
        (lambda r: r["metadata"].update(storage_block_id="7f0c5b2e-0000-4000-8000-000000000000"), "storage block"),
        (lambda r: r.update(result=json.dumps({"item": "b"})), "result keys"),
        (lambda r: r.update(extra=1), "not a result record"),
    ]:
        bad = json.loads(json.dumps(good))
        edit(bad)
        record.write_text(json.dumps(bad))
        with pytest.raises(RecordRefused, match=words) as err:
            read_record(record)
        assert str(record) in str(err.value)
    record.write_text('{"metadata": {}, "metadata": {}, "result": ""}')
    with pytest.raises(RecordRefused, match="duplicate key 'metadata'"):
        read_record(record)
