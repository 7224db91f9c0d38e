"""Prefect's temporary server dies with the process that started it, and a stale one is cleaned up.

Without PREFECT_API_URL, Prefect starts a temporary API server (`python -m uvicorn ...
prefect.server.api.server:create_app`) and stops it at exit. A process killed by a signal never
runs its exit handlers, so the server was left running (parent 1, listening, using CPU). Here:

- the server is started through this file as a small guard: it records the starting process's pid
  and runs uvicorn in-process with a thread that stops it (SIGTERM, then exit) once that parent is
  gone. (PR_SET_PDEATHSIG fires when the *thread* that forked exits, and Prefect may start the server
  from a worker thread: polling the parent pid is the reliable test.)
- before a server starts, orphaned temporary servers of this checkout (same PREFECT_HOME) that an
  older run left behind are stopped (`reap_stale`).

`install()` wraps the `subprocess` that Prefect's server module uses; flows/prefect_env.py calls it
once that module is imported (importing it costs seconds, so only runs that start a server pay).
Run as a script, this file is the guard: `python flows/server.py <parent pid> -m uvicorn <args>`.
"""
from __future__ import annotations

import logging
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time
import types

GUARD = pathlib.Path(__file__).resolve()
APP = "prefect.server.api.server:create_app"
POLL_S = 0.5
GRACE_S = 10.0


def guarded(args: list[str]) -> list[str]:
    """Prefect's server command [python, -m, uvicorn, ...] run through the guard, tied to this process."""
    if list(args[:3]) == [sys.executable, "-m", "uvicorn"]:
        return [sys.executable, str(GUARD), str(os.getpid()), *args[1:]]
    return list(args)


def _proc(pid: str, name: str) -> bytes:
    try:
        return pathlib.Path("/proc", pid, name).read_bytes()
    except OSError:
        return b""


def _alive(pid: int) -> bool:
    # the guard runs as a bare script (python flows/server.py ...): it imports nothing of psag, so this
    # twin of psag.contracts.atomic._pid_alive stays here
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def stale_servers(prefect_home: str | os.PathLike) -> list[int]:
    """Temporary Prefect servers of this checkout (their PREFECT_HOME) whose starting process is gone."""
    home = f"PREFECT_HOME={pathlib.Path(prefect_home)}".encode()
    found = []
    for pid in (p for p in os.listdir("/proc") if p.isdigit() and int(p) != os.getpid()):
        argv = _proc(pid, "cmdline").split(b"\0")
        if APP.encode() not in argv:
            continue
        env = _proc(pid, "environ").split(b"\0")
        if home not in env or b"PREFECT__SERVER_EPHEMERAL=1" not in env:
            continue
        stat = _proc(pid, "stat")
        ppid = int(stat.rsplit(b")", 1)[1].split()[1]) if stat else 0
        parent = int(argv[2]) if len(argv) > 2 and argv[1] == str(GUARD).encode() else ppid
        if ppid == 1 or not _alive(parent):
            found.append(int(pid))
    return found


def reap_stale(prefect_home: str | os.PathLike) -> list[int]:
    """Stop the stale temporary servers of this checkout (SIGTERM, then SIGKILL); their pids."""
    pids = stale_servers(prefect_home)
    for pid in pids:
        _signal(pid, signal.SIGTERM)
    deadline = time.monotonic() + GRACE_S
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    for pid in pids:
        _signal(pid, signal.SIGKILL)
    return pids


def _signal(pid: int, sig: int) -> None:
    try:
        os.kill(pid, sig)
    except ProcessLookupError:
        pass


def install(server_module: types.ModuleType) -> None:
    """Make `server_module` (prefect.server.api.server) start its temporary servers guarded."""
    real = server_module.subprocess
    if getattr(real, "_psag_guarded", False):
        return

    class GuardedSubprocess(types.ModuleType):
        _psag_guarded = True

        def __getattr__(self, name):
            return getattr(real, name)

        @staticmethod
        def Popen(args, *rest, **kwargs):  # noqa: N802 (subprocess's name)
            command = guarded(args)
            if command[1:2] == [str(GUARD)]:  # a temporary server: clear stale ones first
                reap_stale(os.environ.get("PREFECT_HOME", ""))
            return real.Popen(command, *rest, **kwargs)

    server_module.subprocess = GuardedSubprocess("subprocess")
    server_module.subprocess_server_logger.addFilter(_say_what_to_do)


def _say_what_to_do(record: logging.LogRecord) -> bool:
    """Prefect's start-up banner points at its docs; say instead what a user of this checkout can do."""
    text = record.getMessage()
    if text.startswith("Starting temporary server on "):
        record.msg, record.args = (text.splitlines()[0] + " for this run (`psag dashboard` keeps one running "
                                   "for every run of this checkout and shows them)"), ()
    return True


def _watch(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(POLL_S)
    os.kill(os.getpid(), signal.SIGTERM)  # uvicorn shuts down cleanly on SIGTERM
    time.sleep(GRACE_S)
    os._exit(1)


def _guard_main(argv: list[str]) -> None:
    parent, rest = int(argv[0]), argv[1:]
    if rest[:2] != ["-m", "uvicorn"]:
        sys.exit(f"flows/server.py: expected <parent pid> -m uvicorn <args>, got {argv}")
    if os.getppid() != parent:
        sys.exit(0)  # the parent died before the server started
    threading.Thread(target=_watch, args=(parent,), daemon=True, name="parent-watch").start()
    import runpy
    sys.path.pop(0)  # this file's folder (flows/) must not shadow installed modules
    sys.argv = ["uvicorn", *rest[2:]]
    runpy.run_module("uvicorn", run_name="__main__", alter_sys=True)


if __name__ == "__main__":
    _guard_main(sys.argv[1:])
