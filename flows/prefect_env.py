"""Prefect's environment for this checkout; imported before Prefect itself.

PREFECT_HOME (server database, settings) and result storage live in the repository's ignored
`.prefect/` folder, never in the home folder, so a fresh clone starts clean and never sees paths of
another checkout. When `psag dashboard` runs a local server for this checkout, runs report to it
(and skip starting a temporary server, about 8 s per process). A temporary server dies with the
process that started it (flows/server.py). `require_api()` checks a configured PREFECT_API_URL
before any flow runs: one line naming the URL and exit status 2 when it does not answer in time.
"""
from __future__ import annotations

import importlib.abc
import importlib.util
import json
import os
import pathlib
import sys
import urllib.error
import urllib.request

ROOT = pathlib.Path(__file__).resolve().parents[1]
PREFECT_DIR = ROOT / ".prefect"
RESULTS_DIR = PREFECT_DIR / "results"
DASHBOARD_FILE = PREFECT_DIR / "dashboard.json"
SERVER_MODULE = "prefect.server.api.server"
API_TIMEOUT_S = 5.0


def server_alive(api_url: str, timeout: float = 0.5) -> bool:
    try:
        with urllib.request.urlopen(api_url.rstrip("/") + "/health", timeout=timeout) as resp:
            return resp.status == 200
    except OSError:
        return False


def api_problem(api_url: str, timeout: float = API_TIMEOUT_S) -> str | None:
    """None if the Prefect API at `api_url` answers its health check within `timeout`, else why not."""
    try:
        with urllib.request.urlopen(api_url.rstrip("/") + "/health", timeout=timeout) as resp:
            return None if resp.status == 200 else f"health check answered HTTP {resp.status}"
    except urllib.error.HTTPError as exc:
        return f"health check answered HTTP {exc.code}"
    except TimeoutError:
        return f"no answer within {timeout:g} s"
    except (OSError, ValueError) as exc:  # refused, unknown host, malformed URL
        reason = getattr(exc, "reason", exc)
        return f"{getattr(reason, 'strerror', None) or reason}"


def require_api(timeout: float = API_TIMEOUT_S) -> None:
    """Before any flow runs: a PREFECT_API_URL that does not answer is one line on stderr and exit 2
    (Prefect itself would hang on a server that accepts but never answers, or print a long traceback)."""
    url = os.environ.get("PREFECT_API_URL")
    if not url:
        return  # a temporary server will be started
    problem = api_problem(url, timeout)
    if problem:
        print(f"psag: the Prefect API at {url} (PREFECT_API_URL) does not answer: {problem}; start it "
              "(psag dashboard) or unset PREFECT_API_URL to use a temporary server", file=sys.stderr)
        raise SystemExit(2)


class _GuardServerOnImport(importlib.abc.MetaPathFinder):
    """Once Prefect imports its server module (only to start a temporary server), tie the servers it
    starts to this process (flows/server.py)."""

    def find_spec(self, fullname, path, target=None):
        if fullname != SERVER_MODULE:
            return None
        sys.meta_path.remove(self)  # let the normal finders find it
        spec = importlib.util.find_spec(fullname)
        if spec is None or not hasattr(spec.loader, "exec_module"):
            return spec
        run_module = spec.loader.exec_module

        def exec_module(module):
            run_module(module)
            _install_guard(module)

        spec.loader.exec_module = exec_module
        return spec


def _install_guard(module) -> None:
    from flows import server
    server.install(module)


def guard_temporary_servers() -> None:
    if SERVER_MODULE in sys.modules:
        _install_guard(sys.modules[SERVER_MODULE])
    elif not any(isinstance(f, _GuardServerOnImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _GuardServerOnImport())


def configure(dashboard_file: pathlib.Path = DASHBOARD_FILE) -> None:
    PREFECT_DIR.mkdir(exist_ok=True)
    guard_temporary_servers()
    os.environ["PREFECT_HOME"] = str(PREFECT_DIR)
    os.environ.setdefault("PREFECT_LOCAL_STORAGE_PATH", str(RESULTS_DIR))
    os.environ.setdefault("PREFECT_SERVER_ANALYTICS_ENABLED", "false")  # no network here
    # the temporary server needs ~8 s on an idle 2-core machine, far longer under load (default: 20 s)
    os.environ.setdefault("PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS", "180")
    if "PREFECT_API_URL" not in os.environ and dashboard_file.is_file():
        try:
            url = json.loads(dashboard_file.read_text())["api_url"]
        except (ValueError, KeyError, TypeError):
            return  # a damaged file: run with a temporary server as if there were none
        if server_alive(url):
            os.environ["PREFECT_API_URL"] = url


configure()
