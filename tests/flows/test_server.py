"""The temporary Prefect server dies with the process that started it (kill -9 included), and a
stale one of this checkout is stopped before the next one starts; a dead or silent API is one line, exit 2."""
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request

import pytest

from flows import prefect_env, server

ROOT = prefect_env.ROOT


def gone(pid, within):
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        stat = open(f"/proc/{pid}/stat").read() if os.path.exists(f"/proc/{pid}/stat") else ""
        if stat.rsplit(")", 1)[-1].split()[:1] == ["Z"]:
            return True  # exited, waiting for init to reap it
        time.sleep(0.2)
    return False


def test_server_dies_with_its_parent_on_kill_9():
    code = ("import flows, sys, time\n"
            "from prefect.server.api.server import SubprocessASGIServer\n"
            "s = SubprocessASGIServer(); s.start(timeout=240)\n"
            "print(s.server_process.pid, s.api_url, flush=True); time.sleep(600)\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop("PREFECT_API_URL", None)
    parent = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)
    try:
        pid, url = parent.stdout.readline().split()
        pid = int(pid)
        with urllib.request.urlopen(url + "/health", timeout=10) as resp:
            assert resp.status == 200  # a real server, answering
        assert str(server.GUARD) in open(f"/proc/{pid}/cmdline").read()
    finally:
        parent.send_signal(signal.SIGKILL)
        parent.wait()
    assert gone(pid, within=30), f"temporary server {pid} outlived its parent's kill -9"


def orphan(cmd, env):
    """Start `cmd` as an orphan (its starter exits at once, as after a kill -9); its pid."""
    starter = ("import subprocess, sys; p = subprocess.Popen(sys.argv[1:], start_new_session=True,"
               " stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL); print(p.pid)")
    out = subprocess.run([sys.executable, "-c", starter, *cmd], env=env, capture_output=True, text=True, check=True)
    return int(out.stdout)


def test_stale_server_of_this_checkout_is_reaped_others_are_not(tmp_path):
    sleeper = [sys.executable, "-c", "import time; time.sleep(120)", server.APP]
    ours = dict(os.environ, PREFECT_HOME=str(tmp_path / "ours"), PREFECT__SERVER_EPHEMERAL="1")
    theirs = dict(ours, PREFECT_HOME=str(tmp_path / "another-checkout"))
    stale, foreign = orphan(sleeper, ours), orphan(sleeper, theirs)
    live = subprocess.Popen(sleeper, env=ours)  # its starter (this test) is alive: not stale
    try:
        time.sleep(0.5)
        assert server.reap_stale(tmp_path / "ours") == [stale]
        assert gone(stale, within=10)
        assert live.poll() is None and not gone(foreign, within=0.5)
    finally:
        live.kill()
        live.wait()
        os.kill(foreign, signal.SIGKILL)


@pytest.fixture
def silent_port():
    """A port that accepts connections (the kernel's backlog) but never answers."""
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(8)
    yield sock.getsockname()[1]
    sock.close()


def dead_port():
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    sock.close()
    return port


@pytest.mark.parametrize("kind", ["silent", "dead"])
def test_unanswering_api_is_one_line_and_exit_2(kind, request):
    port = request.getfixturevalue("silent_port") if kind == "silent" else dead_port()
    url = f"http://127.0.0.1:{port}/api"
    env = dict(os.environ, PYTHONPATH=str(ROOT), PREFECT_API_URL=url)
    t0 = time.monotonic()
    out = subprocess.run([sys.executable, "-c", "from flows import prefect_env; prefect_env.require_api(timeout=2)"],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and url in lines[0], out.stderr
    assert ("no answer within 2 s" if kind == "silent" else "refused") in lines[0]
    assert time.monotonic() - t0 < 30


def test_the_temporary_server_banner_says_what_to_do_here():
    import logging

    from flows import server
    msg = ("Starting temporary server on http://127.0.0.1:8587\nSee "
           "https://www.prefect.io/docs/v3/concepts/server#how-to-guides for more information on running a "
           "dedicated Prefect server.")
    record = logging.LogRecord("prefect", logging.INFO, __file__, 1, msg, (), None)
    assert server._say_what_to_do(record) is True
    text = record.getMessage()
    assert text.startswith("Starting temporary server on http://127.0.0.1:8587 for this run")
    assert "psag dashboard" in text and "prefect.io" not in text and "\n" not in text
    other = logging.LogRecord("prefect", logging.INFO, __file__, 1, "Stopping temporary server", (), None)
    assert server._say_what_to_do(other) and other.getMessage() == "Stopping temporary server"
