"""The `psag` command line: run one stage, the batch of all stages, or the Prefect dashboard.

    psag run corpus [--profile ci] [--video pouring_liquid ...]
    psag batch [--profile ci]
    psag dashboard [--port 4200]
    psag stages

Exit status: 0 all done, 1 some video or stage failed (the others were done), 2 bad parameters
or usage. Prefect is imported only by the commands that need it (flows/ holds all of it).
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import signal
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
DEFAULT_PARAMS = ROOT / "params.yaml"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="psag", description=(
        "PSAG: one-shot imitation of manipulation from a single demonstration video. "
        "Each stage maps a cached Prefect task over the videos; `dvc repro` calls these commands."))
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp):
        sp.add_argument("--profile", help="profile of params.yaml (default: env PSAG_PROFILE, then the file's `profile`)")
        sp.add_argument("--params", default=str(DEFAULT_PARAMS), help="parameter file (default: %(default)s)")

    run = sub.add_parser("run", help="run one stage over its videos")
    run.add_argument("stage", help="stage name, e.g. corpus (see `psag stages`)")
    run.add_argument("--video", action="append", metavar="ID",
                     help="run only this video (repeatable); manifest and metrics are then left alone")
    common(run)
    batch = sub.add_parser("batch", help="run every stage that exists, in pipeline order")
    common(batch)
    dash = sub.add_parser("dashboard", help="start a local Prefect server; runs of this checkout show in its UI")
    dash.add_argument("--host", default="127.0.0.1")
    dash.add_argument("--port", type=int, default=4200)
    sub.add_parser("stages", help="list the pipeline's stages and which exist")
    return p


def _fail(message: str, code: int) -> int:
    print(f"psag: {message}", file=sys.stderr)
    return code


def _run_flow(call) -> int:
    from psag.config import ConfigError
    from flows.batch import BatchFailed
    from flows.cached import StageFailed

    try:
        result = call()
    except (StageFailed, BatchFailed) as exc:
        return _fail(str(exc), 1)
    except (ConfigError, ValueError) as exc:
        return _fail(str(exc), 2)
    print(result.summary() if hasattr(result, "summary") else "\n".join(result.values()))
    return 0


def cmd_run(args) -> int:
    import importlib

    from psag.config import ConfigError
    from flows.batch import stage_flow_of
    try:
        stage_flow = stage_flow_of(args.stage)
        check = getattr(importlib.import_module(f"flows.{args.stage}"), "check", None)
        if check is not None:  # bad parameters are named before a Prefect server is started
            check(profile=args.profile, videos=args.video, params_path=args.params)
    except (ConfigError, ValueError) as exc:
        return _fail(str(exc), 2)
    return _run_flow(lambda: stage_flow(profile=args.profile, videos=args.video, params_path=args.params))


def cmd_batch(args) -> int:
    from flows.batch import batch_flow
    return _run_flow(lambda: batch_flow(profile=args.profile, params_path=args.params))


def cmd_stages(_args) -> int:
    from flows.batch import PIPELINE, available_stages
    have = set(available_stages())
    for stage in PIPELINE:
        print(f"{stage:10s} {'ready' if stage in have else 'not yet built'}")
    return 0


def cmd_dashboard(args) -> int:
    from flows import prefect_env  # sets PREFECT_HOME inside the repository; no Prefect import
    ui = f"http://{args.host}:{args.port}"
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
    server = subprocess.Popen([str(exe), "server", "start", "--host", args.host, "--port", str(args.port)], env=env)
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


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    return {"run": cmd_run, "batch": cmd_batch, "dashboard": cmd_dashboard, "stages": cmd_stages}[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
