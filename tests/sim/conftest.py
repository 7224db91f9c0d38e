import pytest


@pytest.fixture(scope="session")
def small_box():
    """A 0.2 m box at 20 cells (1 cm), the coarse size the tests run at."""
    return dict(box_lo=(0.0, 0.0, 0.0), box_hi=(0.2, 0.2, 0.2), res=20)
