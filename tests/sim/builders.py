"""Small scene builders shared by the engine tests."""
import numpy as np

import psag.sim as sim


def block(name, mat, half, center, dx, seed=0):
    """A box of material at 8 particles per cell."""
    return sim.ParticleBody.fill(name, mat, [sim.Shape.box(half)], pos=center, spacing=dx / 2, seed=seed)


def top_height(state, body, quantile=0.95):
    return float(np.quantile(state.x[state.of(body)][:, 2], quantile))
