import pytest


@pytest.fixture(scope="session")
def prefect_server():
    """One temporary Prefect server and database for the session (starting one costs ~8-20 s here)."""
    import flows  # noqa: F401  (configures Prefect's environment first)
    from prefect.testing.utilities import prefect_test_harness

    with prefect_test_harness(server_startup_timeout=180):
        yield
