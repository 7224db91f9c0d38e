import os

import pytest


@pytest.fixture(scope="session")
def small_box():
    """A 0.2 m box at 20 cells (1 cm), the coarse size the tests run at."""
    return dict(box_lo=(0.0, 0.0, 0.0), box_hi=(0.2, 0.2, 0.2), res=20)


@pytest.fixture(scope="session", autouse=True)
def _simulator_device():
    """PSAG_TEST_DEVICE=cuda:0: the simulators these tests make without naming a device run there
    (benchmarks/gpu_run.sh runs the finite-difference and adjoint tests on the card that way)."""
    device = os.environ.get("PSAG_TEST_DEVICE")
    if not device:
        yield
        return
    import psag.sim.simulator as simulator

    mp = pytest.MonkeyPatch()
    defaults = list(simulator.Simulator.__init__.__defaults__)
    defaults[0] = device
    mp.setattr(simulator.Simulator.__init__, "__defaults__", tuple(defaults))
    yield
    mp.undo()
