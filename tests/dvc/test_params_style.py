"""params.yaml is written the way DVC writes it back, so `dvc exp run -S key=value` changes one line.

DVC rewrites the file through its own YAML round trip (dvc.utils.serialize.modify_yaml); a flow-style
mapping or list is expanded there, so the experiment's diff would show every such entry."""
import difflib
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
modify_yaml = pytest.importorskip("dvc.utils.serialize").modify_yaml


def _changed_lines(before: str, after: str) -> list[str]:
    return [l for l in difflib.unified_diff(before.splitlines(), after.splitlines(), lineterm="", n=0)
            if l[:1] in "+-" and not l.startswith(("+++", "---"))]


@pytest.mark.parametrize("path, value", [
    (("corpus", "render", "fps"), 15.0),
    (("corpus", "videos", "pouring_liquid", "seed"), 1),
    (("depth", "gaps"), [1, 2]),
    (("profiles", "ci", "corpus", "sim", "res"), 24),
])
def test_setting_one_key_as_dvc_does_changes_one_entry(tmp_path, path, value):
    params = tmp_path / "params.yaml"
    shutil.copy(ROOT / "params.yaml", params)
    before = params.read_text()
    with modify_yaml(params) as data:
        node = data
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    changed = _changed_lines(before, params.read_text())
    # one line out, the new value in (a list value is written one item per line)
    n_new = len(value) if isinstance(value, list) else 1
    assert len([l for l in changed if l.startswith("+")]) <= n_new, changed
    assert len([l for l in changed if l.startswith("-")]) <= (len(value) if isinstance(value, list) else 1) + 1, changed
