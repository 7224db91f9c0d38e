"""Write or check the code deps of every dvc.yaml stage: the files its cache key hashes (flows.stage_flow.code_files).

    .venv/bin/python scripts/dvc_deps.py          # rewrite the code entries of each stage's deps
    .venv/bin/python scripts/dvc_deps.py --check  # exit 1 naming every missing or extra code dep

A dep is code when it is a .py file or a folder holding .py files; data deps (data/..., scene specs)
are kept as written.
"""
from __future__ import annotations

import argparse
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from flows.stage_flow import code_files  # noqa: E402
from psag import stages  # noqa: E402


def stage_code_files(name: str) -> list[str]:
    return code_files(stages.get(name))

_ENTRY = re.compile(r"^(\s*)- ([^\s#]+)\s*(#.*)?$")


def is_code(dep: str, root: pathlib.Path = ROOT) -> bool:
    path = root / dep
    return dep.endswith(".py") or (path.is_dir() and any(path.rglob("*.py")))


def _stage_blocks(lines: list[str]):
    """(stage name, index of its `deps:` line, index after its last dep entry) per stage."""
    stage, i = None, 0
    while i < len(lines):
        m = re.match(r"^  (\w[\w-]*):\s*$", lines[i])
        if m:
            stage = m.group(1)
        if stage and re.match(r"^    deps:\s*$", lines[i]):
            j = i + 1
            while j < len(lines) and (re.match(r"^      (- |#)", lines[j])):
                j += 1
            yield stage, i, j
            i = j
            continue
        i += 1


def problems(dvc_path: pathlib.Path = ROOT / "dvc.yaml") -> dict[str, list[str]]:
    """Per stage, the code deps that are missing from dvc.yaml or should not be there."""
    import yaml
    out = {}
    for name, spec in yaml.safe_load(dvc_path.read_text())["stages"].items():
        have = {d for d in spec.get("deps", []) if is_code(d)}
        want = set(stage_code_files(name))
        wrong = [f"missing {d}" for d in sorted(want - have)] + [f"extra {d}" for d in sorted(have - want)]
        if wrong:
            out[name] = wrong
    return out


def write(dvc_path: pathlib.Path = ROOT / "dvc.yaml") -> None:
    lines = dvc_path.read_text().splitlines()
    for name, start, end in reversed(list(_stage_blocks(lines))):
        kept = []
        for line in lines[start + 1:end]:
            m = _ENTRY.match(line)
            if m and not is_code(m.group(2)):
                kept.append(line)
        code = [f"      - {d}" for d in stage_code_files(name)]
        lines[start + 1:end] = kept + ["      # code: the import closure of the stage (scripts/dvc_deps.py)"] + code
    dvc_path.write_text("\n".join(lines) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args(argv)
    if not args.check:
        write()
    wrong = problems()
    for name, items in wrong.items():
        print(f"dvc.yaml stage {name}: " + ", ".join(items), file=sys.stderr)
    return 1 if wrong else 0


if __name__ == "__main__":
    sys.exit(main())
