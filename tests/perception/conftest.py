from tests.flows.conftest import prefect_server  # noqa: F401  (one temporary Prefect server per session)
