"""Prefect flows: the generic stage flow (stage_flow.py) that runs any registered stage
(psag/stages.py), the batch flow over all of them, and what the `psag` commands do (commands.py).

The Prefect environment is configured here, before anything imports Prefect.
"""
from . import prefect_env  # noqa: F401  (side effect: PREFECT_HOME and storage inside the repository)
