"""Where a stage's items run: in this process one after another, or on Dask worker processes
through Prefect's DaskTaskRunner (prefect-dask).

    engine "off"            in this process, in order (what a flow called directly does)
    engine "local"          a local Dask cluster of worker processes, one thread each, as many as
                            `workers` (default: the machine's cores), started for the command and
                            shared by every stage of a batch
    engine "tcp://host:8786"  an existing Dask cluster (its workers must see this checkout's files
                            at the same paths: items read and write the workspace, records go to
                            .prefect/results)

The command line chooses with `--dask` / `--workers`, else env PSAG_DASK / PSAG_WORKERS, else
"local". Results and caching do not change with the engine: the flow computes every key and checks
every record itself, the tasks only run the items (flows/cached.py).
"""
from __future__ import annotations

import contextlib
import logging
import os
from typing import Iterator

ENV_ENGINE = "PSAG_DASK"
ENV_WORKERS = "PSAG_WORKERS"
DEFAULT = "local"


def choose(engine: str | None = None, workers: int | None = None) -> tuple[str, int | None]:
    """The engine and local worker count in force: arguments, then the environment, then "local"."""
    engine = engine or os.environ.get(ENV_ENGINE) or DEFAULT
    if workers is None and os.environ.get(ENV_WORKERS):
        try:
            workers = int(os.environ[ENV_WORKERS])
        except ValueError:
            raise ValueError(f"{ENV_WORKERS}={os.environ[ENV_WORKERS]!r}: expected a number of workers") from None
    if workers is not None and workers < 1:
        raise ValueError(f"workers: expected at least 1, got {workers}")
    if engine not in ("off", "local") and "://" not in engine:
        raise ValueError(f"dask: expected 'off', 'local' or a scheduler address like tcp://host:8786, got {engine!r}")
    return engine, workers


@contextlib.contextmanager
def scheduler(engine: str, workers: int | None = None) -> Iterator[str | None]:
    """The Dask scheduler address the stages submit to (None: run in this process)."""
    if engine == "off":
        yield None
        return
    if engine != "local":
        yield engine
        return
    from distributed import LocalCluster

    n = workers or os.cpu_count() or 1
    # processes, one thread each: warp's CPU kernels and the GIL would serialise threads
    with shared_api(), LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                                    silence_logs=logging.WARNING) as cluster:
        yield cluster.scheduler_address


@contextlib.contextmanager
def shared_api() -> Iterator[str]:
    """One Prefect API for this process and its workers. Without PREFECT_API_URL each worker process
    would start a temporary server of its own (a minute each on a loaded machine): start the one this
    process would start anyway (Prefect's SubprocessASGIServer, a singleton, guarded by
    flows/server.py) before the workers, and hand its address down through the environment."""
    url = os.environ.get("PREFECT_API_URL")
    if url:
        yield url
        return
    from prefect.server.api.server import SubprocessASGIServer
    from prefect.settings import PREFECT_API_URL, temporary_settings

    server = SubprocessASGIServer()
    # a singleton: inside a flow that started it (the batch flow's own temporary server) it is running
    # already, and stopping it here would cut that flow off from its API before it reports its end
    # (`psag batch` then exited 1 with every stage done)
    started_here = not server.running
    server.start()
    os.environ["PREFECT_API_URL"] = server.api_url
    try:
        with temporary_settings(updates={PREFECT_API_URL: server.api_url}):
            yield server.api_url
    finally:
        os.environ.pop("PREFECT_API_URL", None)
        if started_here:
            server.stop()


def task_runner(address: str):
    from prefect_dask import DaskTaskRunner
    return DaskTaskRunner(address=address)
