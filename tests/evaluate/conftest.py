import pytest


@pytest.fixture(scope="session")
def prefect_server():
    """One temporary Prefect server for the session; a loaded 2-core machine needs minutes to start it."""
    import flows  # noqa: F401  (configures Prefect's environment first)
    from prefect.testing.utilities import prefect_test_harness

    with prefect_test_harness(server_startup_timeout=240):
        yield
