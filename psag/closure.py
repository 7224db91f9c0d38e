"""The import closure of a module inside the repository: the code a stage's outputs depend on.

A static walk of the AST (no import runs): every `import a.b` and `from .x import y` anywhere in a
file (lazy imports inside functions too), relative imports resolved, and the `__init__.py` of every
package on the way (importing a.b.c runs a/__init__.py and a/b/__init__.py). A string literal that
is exactly the dotted name of a repository module counts as an import too: registries that load
modules by name with importlib (the perception backends) name them so. Modules outside the
repository (the standard library, installed packages) end the walk.
"""
from __future__ import annotations

import ast
import os
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]


def module_file(name: str, root: pathlib.Path) -> pathlib.Path | None:
    """The file of dotted module `name` inside `root` (a module or a package's __init__.py)."""
    base = root.joinpath(*name.split("."))
    for cand in (base.with_suffix(".py"), base / "__init__.py"):
        if cand.is_file():
            return cand
    return None


def _parse(path: pathlib.Path, tries: int = 5) -> ast.AST:
    """ast.parse, again when CPython 3.11's AST builder trips over another thread compiling at the same
    time (its recursion counter is shared: "AST constructor recursion depth mismatch", cpython
    gh-106905); the Dask client's threads import modules while a flow computes its code key."""
    for attempt in range(tries):
        try:
            return ast.parse(path.read_bytes(), filename=str(path))
        except SystemError as exc:
            if "recursion depth mismatch" not in str(exc) or attempt == tries - 1:
                raise


def _package_of(name: str, path: pathlib.Path) -> str:
    return name if path.name == "__init__.py" else name.rpartition(".")[0]


def _imported(tree: ast.AST, name: str, path: pathlib.Path) -> set[str]:
    """Dotted names a module's source may import (some are attributes, not modules: dropped later)."""
    out = set()
    package = _package_of(name, path)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".") if package else []
                if node.level - 1 > len(parts):
                    raise ImportError(f"{path}: relative import beyond the top-level package")
                base = ".".join(parts[:len(parts) - (node.level - 1)] + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            if base:
                out.add(base)
            out.update(f"{base}.{a.name}" if base else a.name for a in node.names if a.name != "*")
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            text = node.value.split(":")[0]  # "pkg.module:Class" as registries write it
            if text.count(".") and all(p.isidentifier() for p in text.split(".")):
                out.add(text)
    return out


def _with_parents(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts) + 1)]


def import_closure(entry_module: str, repo_root: str | os.PathLike = ROOT) -> list[str]:
    """Sorted repository-relative paths (posix) of every file `entry_module` imports, itself included."""
    root = pathlib.Path(repo_root).resolve()
    if module_file(entry_module, root) is None:
        raise ModuleNotFoundError(f"module {entry_module!r} is not a file inside {root}")
    seen: dict[str, pathlib.Path] = {}
    todo = [entry_module]
    while todo:
        for name in _with_parents(todo.pop()):
            if name in seen:
                continue
            path = module_file(name, root)
            if path is None:
                continue  # outside the repository, or an attribute of a module (from m import func)
            seen[name] = path
            tree = _parse(path)
            todo.extend(_imported(tree, name, path))
    return sorted(p.relative_to(root).as_posix() for p in set(seen.values()))
