"""The batch flow: a corpus through every registered stage, in pipeline order (psag/stages.py).

A failing stage is reported at the end and the later stages still run on what the earlier ones
produced (a stage whose input check fails, e.g. graph without a shape library, fails alone).
Every stage's items run on one engine (flows/engine.py): `dask` "off" (in this process), "local" (a
local Dask cluster of `workers` processes, started once for the batch) or a scheduler address.
"""
from __future__ import annotations

from . import prefect_env  # noqa: F401  (before prefect)
from prefect import flow, get_run_logger

from psag import stages

from .cached import StageFailed
from .engine import choose, scheduler
from .stage_flow import stage_flow


class BatchFailed(RuntimeError):
    def __init__(self, failures: dict[str, str]):
        self.failures = failures
        super().__init__("batch: failing stages\n" + "\n".join(f"  {k}: {v}" for k, v in failures.items()))


@flow(name="batch", persist_result=False)
def batch_flow(profile: str | None = None, params_path: str = "params.yaml", root: str | None = None,
               dask: str = "off", workers: int | None = None) -> dict:
    logger = get_run_logger()
    failures, summaries = {}, {}
    with scheduler(*choose(dask, workers)) as address:
        for name in stages.available():
            state = stage_flow(stages.get(name), address)(profile=profile, params_path=params_path, root=root,
                                                         return_state=True)
            if state.is_completed():
                summaries[name] = state.result().summary()
            else:
                exc = state.result(raise_on_failure=False)
                failures[name] = str(exc) if isinstance(exc, StageFailed) else f"{type(exc).__name__}: {exc}"
            logger.info(summaries.get(name) or f"{name}: failed")
    if failures:
        raise BatchFailed(failures)
    return summaries
