"""The code part of every stage's cache key and DVC deps is the import closure of the stage."""
import importlib.util
import pathlib
import shutil

from flows.hashing import code_version
from flows.stage_flow import code_files
from psag import stages
from psag.closure import import_closure

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _repo_copy(tmp_path) -> pathlib.Path:
    for pkg in ("psag", "flows"):
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__", "scenes"))
    return tmp_path


def stage_code_files(name, root):
    return code_files(stages.get(name), root)


def _key(stage, root):
    return code_version(stage_code_files(stage, root), root)


def test_editing_a_module_graph_imports_only_indirectly_changes_its_key(tmp_path):
    root = _repo_copy(tmp_path)
    # graph reaches corpus/meshes.py through corpus/scene.py and objects.py, never by a direct import
    assert "psag/corpus/meshes.py" in stage_code_files("graph", root)
    graph, shapes, perceive = _key("graph", root), _key("shapes", root), _key("perceive", root)
    with open(root / "psag" / "robot" / "report.py", "a") as f:  # no stage imports the robot package
        f.write("\n# edited\n")
    assert (_key("graph", root), _key("shapes", root)) == (graph, shapes)
    with open(root / "psag" / "corpus" / "meshes.py", "a") as f:
        f.write("\n# edited\n")
    assert _key("graph", root) != graph and _key("shapes", root) != shapes
    assert _key("perceive", root) == perceive  # perception reads the corpus through its reader alone


def test_closure_follows_lazy_relative_and_registry_imports(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from . import eager\n")
    (pkg / "sub" / "eager.py").write_text("import os\n")
    (pkg / "sub" / "lazy.py").write_text("X = 1\n")
    (pkg / "sub" / "plugin.py").write_text("Y = 2\n")
    (pkg / "sub" / "unused.py").write_text("Z = 3\n")
    (pkg / "entry.py").write_text(
        "import numpy\n"
        "REGISTRY = {'p': 'pkg.sub.plugin:Plugin'}\n"
        "def f():\n    from .sub.lazy import X\n    return X\n")
    assert import_closure("pkg.entry", tmp_path) == [
        "pkg/__init__.py", "pkg/entry.py", "pkg/sub/__init__.py", "pkg/sub/eager.py", "pkg/sub/lazy.py",
        "pkg/sub/plugin.py"]


def test_dvc_code_deps_of_every_stage_are_its_import_closure():
    spec = importlib.util.spec_from_file_location("dvc_deps", ROOT / "scripts" / "dvc_deps.py")
    dvc_deps = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(dvc_deps)
    assert dvc_deps.problems() == {}
