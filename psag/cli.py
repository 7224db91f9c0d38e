"""The `psag` command line: run one stage, the batch of all stages, or the Prefect dashboard.

    psag run corpus [--profile ci] [--video pouring_liquid ...] [--dask tcp://host:8786] [--workers 2]
    psag batch [--profile ci]
    psag ingest VIDEO.mp4 --prompt "knife. avocado. hand. table." --intrinsics K.yaml [--name ID]
    psag dashboard [--port 4200]
    psag serve [--profile ci]            # the batch flow as a deployment: runs started from the dashboard
    psag stages

Exit status: 0 all done, 1 some video or stage failed (the others were done), 2 bad parameters
or usage. This module parses the command line only: what the commands do with Prefect is in
flows/commands.py, imported when a command runs.
"""
from __future__ import annotations

import argparse
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
DEFAULT_PARAMS = ROOT / "params.yaml"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="psag", description=(
        "PSAG: one-shot imitation of manipulation from a single demonstration video. "
        "Each stage maps a cached Prefect task over its items; `dvc repro` calls these commands."))
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp):
        sp.add_argument("--profile", help="profile of params.yaml (default: env PSAG_PROFILE, then the file's `profile`)")
        sp.add_argument("--params", default=str(DEFAULT_PARAMS), help="parameter file (default: %(default)s)")
        sp.add_argument("--dask", metavar="ENGINE", help=(
            "where the items run: 'local' (a local Dask cluster of worker processes), a scheduler address "
            "(tcp://host:8786: an existing cluster) or 'off' (this process, one after another); "
            "default: env PSAG_DASK, else local"))
        sp.add_argument("--workers", type=int, metavar="N",
                        help="worker processes of the local Dask cluster (default: env PSAG_WORKERS, else the cores)")

    run = sub.add_parser("run", help="run one stage over its items")
    run.add_argument("stage", help="stage name, e.g. corpus (see `psag stages`)")
    run.add_argument("--video", action="append", metavar="ID",
                     help="run only this video (repeatable); the stage's metrics are then left alone")
    common(run)
    batch = sub.add_parser("batch", help="run every registered stage, in pipeline order")
    common(batch)
    dash = sub.add_parser("dashboard", help="start a local Prefect server; runs of this checkout show in its UI")
    dash.add_argument("--host", default="127.0.0.1")
    dash.add_argument("--port", type=int, default=4200)
    serve = sub.add_parser("serve", help=("serve the batch flow as a Prefect deployment (needs `psag dashboard`): "
                                          "start runs with parameters from the dashboard"))
    common(serve)
    sub.add_parser("stages", help="list the pipeline's stages and which exist")
    ing = sub.add_parser("ingest", help="add your own video to the corpus (no ground truth); the stages then take it",
                         description="Check a video, its camera intrinsics and its prompt, and file them under "
                                     "videos/<ID>/; `psag run corpus` (or `dvc repro`) then imports it into the corpus.")
    ing.add_argument("video", help="the video file (anything OpenCV decodes; stored as MP4)")
    ing.add_argument("--prompt", required=True, help='the object categories to look for, e.g. "knife. avocado. hand. table."')
    ing.add_argument("--intrinsics", required=True, metavar="K.yaml",
                     help="camera calibration: width, height and K (3x3) or fx, fy, cx, cy (psag/corpus/calibration.py)")
    ing.add_argument("--name", metavar="ID", help="video id (default: the file's stem)")
    ing.add_argument("--root", default=str(ROOT), help="the checkout whose videos/ receives it (default: %(default)s)")
    ing.add_argument("--params", default=str(DEFAULT_PARAMS), help="parameter file (its corpus.videos ids are taken)")
    return p


def _commands():
    # Prefect lives in flows/ alone; imported only by the commands that run something
    from flows import commands
    return commands


def cmd_run(args) -> int:
    return _commands().run(args.stage, args.profile, args.video, args.params, dask=args.dask, workers=args.workers)


def cmd_batch(args) -> int:
    return _commands().batch(args.profile, args.params, dask=args.dask, workers=args.workers)


def cmd_serve(args) -> int:
    return _commands().serve(args.profile, args.dask, args.workers, args.params)


def cmd_stages(_args) -> int:
    return _commands().list_stages()


def cmd_ingest(args) -> int:
    """No Prefect: a check and a copy. 0 filed, 2 a bad file, named with its problem."""
    from psag.config import ConfigError, load_config
    from psag.corpus.config import CorpusConfig
    from psag.corpus.errors import CorpusError
    from psag.corpus.user import ingest
    try:
        taken = set(load_config("corpus", CorpusConfig, pathlib.Path(args.params)).videos)
        dest = ingest(args.video, args.prompt, args.intrinsics, pathlib.Path(args.root), args.name, taken)
    except (CorpusError, ConfigError) as exc:
        print(f"psag ingest: {exc}", file=sys.stderr)
        return 2
    print(f"added {dest.name}: {dest} (no ground truth); `psag run corpus` or `dvc repro` takes it through the stages")
    return 0


def cmd_dashboard(args) -> int:
    return _commands().dashboard(args.host, args.port)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    return {"run": cmd_run, "batch": cmd_batch, "dashboard": cmd_dashboard, "serve": cmd_serve,
            "stages": cmd_stages, "ingest": cmd_ingest}[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
