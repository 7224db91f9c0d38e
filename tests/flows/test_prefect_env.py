"""Prefect's environment: home inside the repository; a running dashboard is used, a dead one not."""
import http.server
import json
import os
import threading

import pytest

from flows import prefect_env


@pytest.fixture
def health_server():
    class Health(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            self.send_response(200 if self.path == "/api/health" else 404)
            self.end_headers()
            self.wfile.write(b"true")

        def log_message(self, *args):
            pass

    server = http.server.HTTPServer(("127.0.0.1", 0), Health)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_port}/api"
    server.shutdown()


def test_home_and_results_are_inside_the_repository():
    assert prefect_env.PREFECT_DIR == prefect_env.ROOT / ".prefect"
    assert os.environ["PREFECT_HOME"] == str(prefect_env.ROOT / ".prefect")
    assert (prefect_env.ROOT / ".gitignore").read_text().count(".prefect/") >= 1


def test_live_dashboard_is_used_dead_one_ignored(health_server, tmp_path, monkeypatch):
    monkeypatch.setenv("PREFECT_HOME", os.environ["PREFECT_HOME"])
    monkeypatch.delenv("PREFECT_API_URL", raising=False)
    marker = tmp_path / "dashboard.json"
    marker.write_text(json.dumps({"api_url": health_server}))
    prefect_env.configure(marker)
    assert os.environ["PREFECT_API_URL"] == health_server
    monkeypatch.delenv("PREFECT_API_URL")
    marker.write_text(json.dumps({"api_url": "http://127.0.0.1:9/api"}))  # nothing listens there
    prefect_env.configure(marker)
    assert "PREFECT_API_URL" not in os.environ
    marker.write_text("{broken")
    prefect_env.configure(marker)
    assert "PREFECT_API_URL" not in os.environ
