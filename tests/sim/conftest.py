import numpy as np
import pytest

import psag.sim as sim


@pytest.fixture(scope="session")
def small_box():
    """A 0.2 m box at 20 cells (1 cm), the coarse size the tests run at."""
    return dict(box_lo=(0.0, 0.0, 0.0), box_hi=(0.2, 0.2, 0.2), res=20)


def block(name, mat, half, center, dx, seed=0):
    return sim.ParticleBody.fill(name, mat, [sim.Shape.box(half)], pos=center, spacing=dx / 2, seed=seed)


def top_height(state, body, quantile=0.95):
    return float(np.quantile(state.x[state.of(body)][:, 2], quantile))
