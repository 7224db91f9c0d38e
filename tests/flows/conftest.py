import pytest


@pytest.fixture(scope="session", autouse=True)
def prefect_server():
    """One temporary Prefect server and database for the whole session (starting one costs ~8 s)."""
    import flows  # noqa: F401  (configures Prefect's environment first)
    from prefect.testing.utilities import prefect_test_harness

    with prefect_test_harness(server_startup_timeout=60):
        yield
