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
        root: str | None = None) -> int:
    from .stage_flow import check, stage_flow
    try:
        stage = stages.get(stage_name)
        check(stage, profile=profile, videos=videos, params_path=params_path, root=root)
    except (ConfigError, ValueError) as exc:   # bad parameters are named before a Prefect server starts
        return _fail(str(exc), 2)
    return _run_flow(lambda: stage_flow(stage)(profile=profile, videos=videos, params_path=params_path, root=root))


def batch(profile: str | None, params_path: str, root: str | None = None) -> int:
    from .batch import batch_flow
    return _run_flow(lambda: batch_flow(profile=profile, params_path=params_path, root=root))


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
