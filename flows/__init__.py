"""Prefect flows: one per stage (flows/<stage>.py) and the batch flow over every stage that exists.

The Prefect environment is configured here, before anything imports Prefect.
"""
from . import prefect_env  # noqa: F401  (side effect: PREFECT_HOME and storage inside the repository)
