"""Items on Dask worker processes (flows/engine.py): the same bytes and records as one worker."""
import json
import os
import pathlib
import subprocess
import sys

import pytest
import yaml

from flows import engine
from flows.stage_flow import stage_flow
from psag import stages

ROOT = pathlib.Path(__file__).resolve().parents[2]
VIDEOS = ("rolling_dough", "cutting_avocado")


def test_engine_choice_follows_arguments_then_environment(monkeypatch):
    monkeypatch.delenv(engine.ENV_ENGINE, raising=False)
    monkeypatch.delenv(engine.ENV_WORKERS, raising=False)
    assert engine.choose() == ("local", None)
    monkeypatch.setenv(engine.ENV_ENGINE, "tcp://10.0.0.5:8786")
    monkeypatch.setenv(engine.ENV_WORKERS, "3")
    assert engine.choose() == ("tcp://10.0.0.5:8786", 3)
    assert engine.choose("off", 1) == ("off", 1)
    with pytest.raises(ValueError, match="'gpu'"):
        engine.choose("gpu")
    with pytest.raises(ValueError, match="at least 1"):
        engine.choose("local", 0)
    monkeypatch.setenv(engine.ENV_WORKERS, "two")
    with pytest.raises(ValueError, match="PSAG_WORKERS='two'"):
        engine.choose("local")


def _files(folder: pathlib.Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _records(root: pathlib.Path) -> dict[str, dict]:
    out = {}
    for p in (root / ".prefect/results").iterdir():
        payload = json.loads(json.loads(p.read_text())["result"])
        payload.pop("facts")   # run times: the only part that may differ
        out[p.name] = payload
    return out


@pytest.mark.slow   # two Dask clusters and their Prefect server: minutes; and its server, gone afterwards,
# leaves Prefect's process-wide clients pointing at it, so later tests of the session lose their API
def test_two_workers_write_the_bytes_and_records_of_one(tmp_path):
    """Two ci corpus videos (shortened to 0.6 s) rendered on a local cluster of 1, then of 2 workers."""
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    ci = params["profiles"]["ci"]["corpus"]["videos"]
    params["corpus"]["videos"] = {v: params["corpus"]["videos"][v] for v in VIDEOS}
    params["profiles"]["ci"]["corpus"]["videos"] = {v: {**ci[v], "seconds": 0.6} for v in VIDEOS}
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    corpus = stages.get("corpus")
    api = os.environ.get("PREFECT_API_URL")
    root, roots = tmp_path / "ws", {n: tmp_path / f"workers{n}" for n in (1, 2)}
    with engine.shared_api():   # one Prefect server for both runs and their workers
        for n, kept in roots.items():
            root.mkdir()        # the same place each time: the Prefect records name absolute paths
            with engine.scheduler("local", n) as address:
                outcome = stage_flow(corpus, address)(profile="ci", params_path=str(tmp_path / "params.yaml"),
                                                      root=str(root))
            assert sorted(outcome.results) == sorted(VIDEOS) and not outcome.cached and not outcome.failed
            root.rename(kept)   # records and all: the next run starts from nothing
    one, two = (_files(r / "data/corpus") for r in roots.values())
    assert set(one) == set(two) and len(one) > 10
    assert [k for k in one if one[k] != two[k]] == []
    assert _records(roots[1]) == _records(roots[2]) and len(_records(roots[1])) == len(VIDEOS)
    assert os.environ.get("PREFECT_API_URL") == api   # the shared server is gone with its context


# In a fresh interpreter: Prefect's temporary server is a process-wide singleton that an earlier test's
# flow may have started already (the test would then see it running before it starts it).
_SERVER_CHECK = """
import os
from flows import engine
from prefect.server.api.server import SubprocessASGIServer
os.environ.pop("PREFECT_API_URL", None)
server = SubprocessASGIServer()
assert not server.running
try:
    server.start()                        # as Prefect does for a flow without an API URL
    with engine.shared_api() as url:
        assert url == server.api_url
    assert server.running, "shared_api stopped a server it did not start"
finally:
    server.stop()
with engine.shared_api() as url:
    own = SubprocessASGIServer()          # the singleton shared_api started itself
    assert own.running and own.api_url == url
assert not own.running, "shared_api left the server it started running"
print("ok")
"""


def test_shared_api_leaves_a_server_it_did_not_start_running():
    # The batch flow runs on Prefect's temporary server (a singleton) and opens the local Dask cluster
    # inside it: leaving that cluster must not stop the flow's server, or the flow cannot report its
    # end (`psag batch` exited 1 after every stage had finished). A server it started, it stops.
    env = {k: v for k, v in os.environ.items() if k != "PREFECT_API_URL"}
    proc = subprocess.run([sys.executable, "-c", _SERVER_CHECK], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=240)
    assert proc.returncode == 0 and proc.stdout.strip().endswith("ok"), proc.stderr[-3000:]
