"""The batch flow: a corpus through every stage that exists, in pipeline order.

A stage exists once flows/<stage>.py does (with `stage_flow`); a failing stage is reported at the
end and the later stages still run on what the earlier ones produced.
"""
from __future__ import annotations

import importlib
import importlib.util

from . import prefect_env  # noqa: F401  (before prefect)
from prefect import flow, get_run_logger

from .cached import StageFailed

PIPELINE = ("corpus", "perceive", "depth", "graph", "ground", "transfer", "execute", "evaluate", "report")


def available_stages() -> list[str]:
    return [s for s in PIPELINE if importlib.util.find_spec(f"flows.{s}") is not None]


def stage_flow_of(stage: str):
    if stage not in PIPELINE:
        raise ValueError(f"unknown stage {stage!r} (stages: {', '.join(PIPELINE)})")
    if stage not in available_stages():
        raise ValueError(f"stage {stage!r} does not exist yet (existing: {', '.join(available_stages())})")
    return importlib.import_module(f"flows.{stage}").stage_flow


class BatchFailed(RuntimeError):
    def __init__(self, failures: dict[str, str]):
        self.failures = failures
        super().__init__("batch: failing stages\n" + "\n".join(f"  {k}: {v}" for k, v in failures.items()))


@flow(name="batch", persist_result=False)
def batch_flow(profile: str | None = None, params_path: str = "params.yaml", root: str | None = None) -> dict:
    logger = get_run_logger()
    failures, summaries = {}, {}
    for stage in available_stages():
        state = stage_flow_of(stage)(profile=profile, params_path=params_path, root=root, return_state=True)
        if state.is_completed():
            summaries[stage] = state.result().summary()
        else:
            exc = state.result(raise_on_failure=False)
            failures[stage] = str(exc) if isinstance(exc, StageFailed) else f"{type(exc).__name__}: {exc}"
        logger.info(summaries.get(stage) or f"{stage}: failed")
    if failures:
        raise BatchFailed(failures)
    return summaries
