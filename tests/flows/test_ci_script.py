""".ci/run: runs `make test` and fails when pytest collected nothing (exit code 5)."""
import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def run_ci_with_make(tmp_path, make_body):
    repo = tmp_path / "repo"
    (repo / ".ci").mkdir(parents=True)
    shutil.copy(ROOT / ".ci" / "run", repo / ".ci" / "run")
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    fake = bin_dir / "make"
    fake.write_text(f"#!/usr/bin/env bash\necho \"make $*\" >> {tmp_path}/calls\n{make_body}\n")
    fake.chmod(0o755)
    env = {**os.environ, "PATH": f"{bin_dir}:{os.environ['PATH']}"}
    proc = subprocess.run(["bash", str(repo / ".ci" / "run")], env=env, capture_output=True, text=True)
    return proc, (tmp_path / "calls").read_text()


@pytest.mark.parametrize("body, rc", [
    ("echo '3 passed'; exit 0", 0),
    ("echo 'collected 0 items'; echo 'no tests ran in 0.01s'; exit 5", 5),
    ("echo 'no tests ran'; exit 0", 5),       # even if something swallowed pytest's exit code
    ("echo '1 failed, 2 passed'; exit 2", 2),
])
def test_ci_runs_make_test_and_refuses_an_empty_run(tmp_path, body, rc):
    proc, calls = run_ci_with_make(tmp_path, body)
    assert calls == "make test\n"
    assert proc.returncode == rc


def test_readme_test_command_is_what_ci_runs():
    readme = (ROOT / "README.md").read_text()
    assert "make test" in readme and "make test" in (ROOT / ".ci" / "run").read_text()
    makefile = (ROOT / "Makefile").read_text()
    assert '$(PYTEST) -m "not slow"' in makefile.split("\ntest: setup", 1)[1].splitlines()[1]
