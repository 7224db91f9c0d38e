"""The README's "Compare parameter versions" workflow, end to end with the real dvc and psag.

In a temporary clone of this working tree on the ci profile, for the corpus stage and the shape
library (the clone's pipeline is the corpus and shapes stages, the corpus with two of its videos,
shortened, so that it runs in minutes): a baseline `dvc repro` is committed; `dvc exp run -S`
changes one video's seed and only that video is rendered again, while `shapes` is not run (DVC
skips it, its outputs and record stay, and `psag run shapes` finds it cached: the library's key
holds no corpus entry); `dvc metrics diff` names only that video; going back (`git checkout` of
the versioned files, `dvc checkout`) restores the earlier video from DVC's cache, after which
neither `dvc repro` nor `psag run` recomputes anything; `dvc exp apply` brings the experiment's
outputs back; and `dvc status` is clean after every step.
"""
from __future__ import annotations

import hashlib
import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]
DVC = pathlib.Path(sys.executable).with_name("dvc")
VIDEOS = ("rolling_dough", "pouring_liquid")   # CHANGED is the one the experiment changes
CHANGED, KEPT = VIDEOS
SECONDS = 0.5                                   # 5 frames at the ci profile's 10 fps
STAGES = ("corpus", "shapes")
SHAPES = "data/shapes/ci"

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not DVC.exists(), reason="dvc is not installed beside this Python")]


def _call(cwd: pathlib.Path, env: dict, *args: str) -> subprocess.CompletedProcess:
    out = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True)
    assert out.returncode == 0, f"{' '.join(args)}: rc {out.returncode}\n{out.stdout[-4000:]}\n{out.stderr[-4000:]}"
    return out


def _run(cwd: pathlib.Path, env: dict, *args: str) -> str:
    out = _call(cwd, env, *args)
    return out.stdout + out.stderr


def _json(cwd: pathlib.Path, env: dict, *args: str):
    return json.loads(_call(cwd, env, *args).stdout or "{}")


def _clone(dest: pathlib.Path) -> None:
    """This working tree's files (tracked and untracked but not ignored) as a fresh repository."""
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, check=True,
                           capture_output=True).stdout.decode().split("\0")
    for rel in filter(None, files):
        src = ROOT / rel
        if src.is_file() and not src.is_symlink():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)
    (dest / ".venv").symlink_to((ROOT / ".venv").resolve())
    (dest / "dvc.lock").unlink(missing_ok=True)   # a fresh project: no stage has run here yet
    pipeline = yaml.safe_load((dest / "dvc.yaml").read_text())
    pipeline["stages"] = {k: pipeline["stages"][k] for k in STAGES}   # the stages run here
    (dest / "dvc.yaml").write_text(yaml.safe_dump(pipeline, sort_keys=False))


def _small_ci_corpus(params_path: pathlib.Path) -> None:
    """The ci profile with two of the corpus's videos, each SECONDS long."""
    params = yaml.safe_load(params_path.read_text())
    params["profile"] = "ci"
    params["corpus"]["videos"] = {v: params["corpus"]["videos"][v] for v in VIDEOS}
    for profile in params["profiles"].values():
        videos = (profile.get("corpus") or {}).get("videos")
        if videos is not None:
            profile["corpus"]["videos"] = {v: videos[v] for v in VIDEOS if v in videos}
    params["profiles"]["ci"]["corpus"]["videos"] = {v: {"seconds": SECONDS} for v in VIDEOS}
    params_path.write_text(yaml.safe_dump(params, sort_keys=False, default_flow_style=False))


def _digest(folder: pathlib.Path) -> str:
    h = hashlib.sha256()
    for p in sorted(folder.rglob("*")):
        if p.is_file():
            h.update(p.relative_to(folder).as_posix().encode() + b"\0" + p.read_bytes())
    return h.hexdigest()


def _clean(repo: pathlib.Path, env: dict) -> None:
    assert _json(repo, env, str(DVC), "status", "--json") == {}


def test_compare_parameter_versions_and_go_back_from_the_cache(tmp_path):
    import flows  # noqa: F401  (Prefect's environment first)
    from prefect.settings import PREFECT_API_URL
    from prefect.testing.utilities import prefect_test_harness

    repo = tmp_path / "psag"
    repo.mkdir()
    _clone(repo)
    _small_ci_corpus(repo / "params.yaml")
    with prefect_test_harness(server_startup_timeout=180):   # one server for every psag run below
        env = {k: v for k, v in os.environ.items() if not k.startswith(("PREFECT_", "PSAG_"))}
        env.update(PYTHONPATH=str(repo), PREFECT_API_URL=PREFECT_API_URL.value(),
                   PSAG_WARP_CACHE=str(ROOT / ".cache" / "warp"), GIT_AUTHOR_NAME="t", GIT_COMMITTER_NAME="t",
                   GIT_AUTHOR_EMAIL="t@example.org", GIT_COMMITTER_EMAIL="t@example.org")
        git = lambda *a: _run(repo, env, "git", *a)  # noqa: E731
        dvc = lambda *a: _run(repo, env, str(DVC), *a)  # noqa: E731
        git("init", "-q")
        git("add", "-A")
        git("commit", "-q", "-m", "the project, ci profile, two short videos")

        # the committed version
        dvc("repro")
        _clean(repo, env)
        git("add", "-A")
        git("commit", "-q", "-m", "baseline outputs")
        before = {v: _digest(repo / "data/corpus" / v) for v in VIDEOS}
        library = _digest(repo / SHAPES)
        timings = {s: json.loads((repo / f"reports/bench/timings/{s}.json").read_text()) for s in STAGES}

        # an experiment: one video's seed; only that video is rendered again, the shape library is not retrained
        out = dvc("exp", "run", "-S", f"+profiles.ci.corpus.videos.{CHANGED}.seed=1")
        assert f"corpus:{CHANGED}: computed" in out and f"corpus:{KEPT}: cached" in out, out[-3000:]
        assert "Stage 'shapes' didn't change, skipping" in out and "shapes:library" not in out, out[-3000:]
        _clean(repo, env)
        assert _digest(repo / "data/corpus" / KEPT) == before[KEPT]
        tried = _digest(repo / "data/corpus" / CHANGED)
        assert tried != before[CHANGED]
        after = {s: json.loads((repo / f"reports/bench/timings/{s}.json").read_text()) for s in STAGES}
        assert after["corpus"][KEPT] == timings["corpus"][KEPT]   # the kept video's record, not a new run
        assert after["shapes"] == timings["shapes"] and _digest(repo / SHAPES) == library
        # and run by hand, the library's key (no corpus entry in it) finds the baseline's record
        rerun = _run(repo, env, str(repo / ".venv/bin/psag"), "run", "shapes", "--profile", "ci")
        assert "(1 cached, 0 computed)" in rerun, rerun[-3000:]
        _clean(repo, env)

        # the comparison names only what changed: that video's results, no timings
        diff = _json(repo, env, str(DVC), "metrics", "diff", "--json")
        changed = diff.get("reports/metrics/corpus.json", {})
        assert changed and all(k.startswith(f"{CHANGED}.") for k in changed), changed
        assert set(diff) == {"reports/metrics/corpus.json"}, diff   # shapes.json unchanged: not listed
        params = _json(repo, env, str(DVC), "params", "diff", "--json")
        assert list(params["params.yaml"]) == [f"profiles.ci.corpus.videos.{CHANGED}.seed"], params

        # going back: the versioned files from git, the outputs from DVC's cache, nothing recomputed
        git("checkout", "HEAD", "--", "params.yaml", "dvc.lock", "reports")
        dvc("checkout")
        _clean(repo, env)
        assert {v: _digest(repo / "data/corpus" / v) for v in VIDEOS} == before and _digest(repo / SHAPES) == library
        back = dvc("repro")
        assert all(f"Stage '{s}' didn't change, skipping" in back for s in STAGES), back[-3000:]
        rerun = _run(repo, env, str(repo / ".venv/bin/psag"), "run", "corpus", "--profile", "ci")
        assert "(2 cached, 0 computed)" in rerun, rerun[-3000:]
        rerun = _run(repo, env, str(repo / ".venv/bin/psag"), "run", "shapes", "--profile", "ci")
        assert "(1 cached, 0 computed)" in rerun, rerun[-3000:]
        _clean(repo, env)
        assert git("status", "--porcelain").strip() == ""

        # and forth again: `dvc exp apply` brings the experiment's outputs back from the cache
        name, = dvc("exp", "list", "--name-only").split()
        dvc("exp", "apply", name)
        _clean(repo, env)
        assert _digest(repo / "data/corpus" / CHANGED) == tried
        assert _digest(repo / "data/corpus" / KEPT) == before[KEPT]
        assert _digest(repo / SHAPES) == library
