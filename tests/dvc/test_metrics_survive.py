"""Metrics survive a failed run: DVC deletes a stage's non-persistent outputs before its command runs,
so a bad parameter used to delete reports/metrics/<stage>.json; every metrics output persists."""
from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import pytest
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]
DVC = pathlib.Path(sys.executable).with_name("dvc")


def test_every_metrics_output_of_the_pipeline_persists():
    stages = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    seen = 0
    for name, stage in stages.items():
        for entry in stage.get("metrics", []):
            (path, flags), = entry.items()
            assert flags.get("persist") is True, f"dvc.yaml stage {name}: metrics {path} is not persist: true"
            seen += 1
    assert seen >= 5


def _run(cwd, *args, ok=True):
    out = subprocess.run(args, cwd=cwd, capture_output=True, text=True)
    if ok:
        assert out.returncode == 0, f"{' '.join(args)}: {out.stdout}\n{out.stderr}"
    return out


@pytest.mark.skipif(not DVC.exists(), reason="dvc is not installed beside this Python")
@pytest.mark.parametrize("persist", [False, True])
def test_a_failing_command_keeps_persistent_metrics_only(tmp_path, persist):
    _run(tmp_path, "git", "init", "-q")
    _run(tmp_path, str(DVC), "init", "-q")
    (tmp_path / "params.yaml").write_text("fail: false\n")
    cmd = (f"{sys.executable} -c \"import json, yaml; p = yaml.safe_load(open('params.yaml'));"
           " assert not p['fail'], 'bad params'; json.dump({'score': 1}, open('m.json', 'w'))\"")
    flags = {"cache": False, "persist": True} if persist else {"cache": False}
    (tmp_path / "dvc.yaml").write_text(yaml.safe_dump(
        {"stages": {"s": {"cmd": cmd, "params": ["fail"], "metrics": [{"m.json": flags}]}}}))
    _run(tmp_path, str(DVC), "repro", "-q")
    assert json.loads((tmp_path / "m.json").read_text()) == {"score": 1}
    (tmp_path / "params.yaml").write_text("fail: true\n")
    failed = _run(tmp_path, str(DVC), "repro", "-q", ok=False)
    assert failed.returncode != 0
    assert (tmp_path / "m.json").exists() is persist
