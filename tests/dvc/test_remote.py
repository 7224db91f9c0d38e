"""The project's DVC remote: a push from one clone is what a second clone pulls.

Runs the real `dvc` in two temporary clones of a small repository that carries the project's own
.dvc/config, so the remote's relative URL resolves as it does beside a real checkout.
"""
from __future__ import annotations

import json
import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DVC = pathlib.Path(sys.executable).with_name("dvc")

pytestmark = pytest.mark.skipif(not DVC.exists(), reason="dvc is not installed beside this Python")


def _run(cwd: pathlib.Path, *args: str) -> str:
    out = subprocess.run(args, cwd=cwd, capture_output=True, text=True)
    assert out.returncode == 0, f"{' '.join(args)} in {cwd}: rc {out.returncode}\n{out.stdout}\n{out.stderr}"
    return out.stdout


def test_push_from_one_clone_pull_into_another(tmp_path):
    first = tmp_path / "first"
    first.mkdir()
    _run(first, "git", "init", "-q")
    _run(first, "git", "config", "user.email", "t@example.org")
    _run(first, "git", "config", "user.name", "t")
    _run(first, str(DVC), "init", "-q")
    shutil.copy(ROOT / ".dvc" / "config", first / ".dvc" / "config")
    (first / "dvc.yaml").write_text(
        f"stages:\n  make:\n    cmd: {sys.executable} -c \"import pathlib; pathlib.Path('out').mkdir(exist_ok=True);"
        " pathlib.Path('out/a.bin').write_bytes(bytes(range(256)) * 40)\"\n"
        "    outs:\n      - out:\n          persist: true\n")
    _run(first, str(DVC), "repro", "-q")
    _run(first, "git", "add", "-A")
    _run(first, "git", "commit", "-q", "-m", "a stage and its lock")
    _run(first, str(DVC), "push", "-q")
    remote = tmp_path / "psag-dvc-remote"       # ../../psag-dvc-remote from first/.dvc/config
    assert remote.is_dir() and any(p.is_file() for p in remote.rglob("*"))

    second = tmp_path / "second"
    _run(tmp_path, "git", "clone", "-q", str(first), str(second))
    assert not (second / "out").exists()
    _run(second, str(DVC), "pull", "-q")
    assert (second / "out" / "a.bin").read_bytes() == (first / "out" / "a.bin").read_bytes()
    # nothing to recompute: the pulled output is what the lock file names
    assert json.loads(_run(second, str(DVC), "status", "--json")) == {}
