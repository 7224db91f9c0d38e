"""What the `psag` commands do with Prefect (psag/cli.py parses the command line and calls these).

Exit status: 0 all done, 1 some item or stage failed (the others were done), 2 bad parameters or
usage (found before any Prefect server starts).
"""
from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys
from typing import Callable, Sequence

from psag import stages
from psag.config import ConfigError

from . import prefect_env


def _fail(message: str, code: int) -> int:
    print(f"psag: {message}", file=sys.stderr)
    return code


def _run_flow(call: Callable) -> int:
    from .batch import BatchFailed
    from .cached import StageFailed

    prefect_env.require_api()   # a PREFECT_API_URL that does not answer: one line, exit 2
    try:
        result = call()
    except (StageFailed, BatchFailed) as exc:
        return _fail(str(exc), 1)
    except (ConfigError, ValueError) as exc:
        return _fail(str(exc), 2)
    print(result.summary() if hasattr(result, "summary") else "\n".join(result.values()))
    return 0


def run(stage_name: str, profile: str | None, videos: Sequence[str] | None, params_path: str,
        root: str | None = None, dask: str | None = None, workers: int | None = None) -> int:
    from .engine import choose, scheduler
    from .stage_flow import check, stage_flow
    try:
        stage = stages.get(stage_name)
        check(stage, profile=profile, videos=videos, params_path=params_path, root=root)
        engine = choose(dask, workers)
    except (ConfigError, ValueError) as exc:   # bad parameters are named before a Prefect server starts
        return _fail(str(exc), 2)
    with scheduler(*engine) as address:
        return _run_flow(lambda: stage_flow(stage, address)(profile=profile, videos=videos, params_path=params_path,
                                                            root=root))


def batch(profile: str | None, params_path: str, root: str | None = None, dask: str | None = None,
          workers: int | None = None) -> int:
    from .batch import batch_flow
    from .engine import choose
    try:
        engine, workers = choose(dask, workers)
    except ValueError as exc:
        return _fail(str(exc), 2)
    return _run_flow(lambda: batch_flow(profile=profile, params_path=params_path, root=root, dask=engine,
                                        workers=workers))


def list_stages() -> int:
    for name in stages.available():
        print(f"{name:10s} ready")
    for name in stages.PLANNED:
        print(f"{name:10s} not yet built")
    return 0


def dashboard(host: str, port: int) -> int:
    ui = f"http://{host}:{port}"
    if prefect_env.server_alive(ui + "/api"):
        print(f"a Prefect server already answers at {ui}")
        return 0
    prefect_env.DASHBOARD_FILE.write_text(json.dumps({"api_url": ui + "/api", "ui_url": ui}) + "\n")
    print(f"Prefect UI at {ui} (Ctrl-C stops it). While it runs, `psag run`, `psag batch` and "
          "`dvc repro` in this checkout report to it.")
    exe = pathlib.Path(sys.executable).with_name("prefect")
    env = dict(os.environ)
    env.pop("PREFECT_API_URL", None)

    def stop(_signum, _frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)  # stop the server on `kill` as on Ctrl-C
    server = subprocess.Popen([str(exe), "server", "start", "--host", host, "--port", str(port)], env=env)
    try:
        return server.wait()
    except KeyboardInterrupt:
        server.terminate()
        try:
            server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.kill()
        return 0
    finally:
        prefect_env.DASHBOARD_FILE.unlink(missing_ok=True)


DEPLOYMENT = "psag-batch"


def batch_deployment(profile: str | None = None, dask: str = "local", workers: int | None = None,
                     params_path: str | None = None):
    """The batch flow as a Prefect deployment of this checkout: its parameters (profile, params_path,
    root, dask, workers) can be changed for each run started from the dashboard."""
    from prefect.deployments.runner import EntrypointType

    from .batch import batch_flow
    params_path = pathlib.Path(params_path or prefect_env.ROOT / "params.yaml").resolve()
    return batch_flow.to_deployment(
        name=DEPLOYMENT, tags=["psag"], entrypoint_type=EntrypointType.MODULE_PATH,  # flows.batch.batch_flow
        # (imported as a module: a file path would lose the package's relative imports)
        description="Every registered stage over the corpus, in pipeline order (psag batch). Parameters: "
                    "profile (ci, default, paper), dask ('local', 'off' or tcp://host:8786), workers.",
        parameters={"profile": profile, "params_path": str(params_path),
                    "root": str(prefect_env.ROOT), "dask": dask, "workers": workers})


def serve(profile: str | None, dask: str | None, workers: int | None, params_path: str | None = None) -> int:
    """Serve the batch deployment until Ctrl-C; runs started from the dashboard execute here."""
    from .engine import choose
    try:
        engine, workers = choose(dask, workers)
    except ValueError as exc:
        return _fail(str(exc), 2)
    if not os.environ.get("PREFECT_API_URL"):
        return _fail("no Prefect server to serve to: start `psag dashboard` first (in another shell)", 2)
    prefect_env.require_api()
    from prefect import serve as prefect_serve
    print(f"serving deployment batch/{DEPLOYMENT}: start a run with parameters from the dashboard's "
          f"Deployments page ({os.environ['PREFECT_API_URL'].removesuffix('/api')}); Ctrl-C stops")
    prefect_serve(batch_deployment(profile, engine, workers, params_path))
    return 0
