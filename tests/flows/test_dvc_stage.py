"""dvc.yaml and the flows agree: what changes a video's cache key is what DVC tracks for the stage."""
import pathlib
import subprocess
import sys

import yaml

from flows import corpus

ROOT = pathlib.Path(__file__).resolve().parents[2]


def stage(name):
    return yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"][name]


def test_corpus_stage_tracks_the_code_the_cache_key_hashes():
    spec = stage("corpus")
    assert set(corpus.CODE_PATHS) <= set(spec["deps"])
    assert spec["cmd"].split()[1:4] == ["run", "corpus", "--profile"]


def test_corpus_stage_tracks_every_flow_module_its_command_loads():
    """A fresh interpreter loads what `psag run corpus` loads; each flows/ file of it is a dep."""
    code = ("import sys, psag.cli, flows.batch, flows.corpus; "
            "print('\\n'.join(sorted(m.__file__ for n, m in sys.modules.items() "
            "if n == 'flows' or n.startswith('flows.'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    loaded = {pathlib.Path(f).relative_to(ROOT).as_posix() for f in out.stdout.split()}
    assert loaded and loaded <= set(stage("corpus")["deps"]), loaded - set(stage("corpus")["deps"])
    assert "psag/cli.py" in stage("corpus")["deps"]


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
