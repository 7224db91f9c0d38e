"""Prefect's environment for this checkout; imported before Prefect itself.

PREFECT_HOME (server database, settings) and result storage live in the repository's ignored
`.prefect/` folder, never in the home folder, so a fresh clone starts clean and never sees paths of
another checkout. When `psag dashboard` runs a local server for this checkout, runs report to it
(and skip starting a temporary server, about 8 s per process).
"""
from __future__ import annotations

import json
import os
import pathlib
import urllib.request

ROOT = pathlib.Path(__file__).resolve().parents[1]
PREFECT_DIR = ROOT / ".prefect"
RESULTS_DIR = PREFECT_DIR / "results"
DASHBOARD_FILE = PREFECT_DIR / "dashboard.json"


def server_alive(api_url: str, timeout: float = 0.5) -> bool:
    try:
        with urllib.request.urlopen(api_url.rstrip("/") + "/health", timeout=timeout) as resp:
            return resp.status == 200
    except OSError:
        return False


def configure(dashboard_file: pathlib.Path = DASHBOARD_FILE) -> None:
    PREFECT_DIR.mkdir(exist_ok=True)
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
