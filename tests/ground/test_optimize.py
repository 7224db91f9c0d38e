"""Eq. 1 on a block and a pusher: each term falls under Adam, the gradient matches finite differences,
each lambda may be zero."""
import numpy as np
import pytest

import psag.sim as sim
from psag.ground.optimize import optimize_subtask

from tests.ground.cases import STEPS, reference_twists, problem, scene

RADIUS = [0.04]


def _run(p, tw0, iters):
    tw, r, rows = optimize_subtask(p, tw0, iters, RADIUS, "block_push")
    return tw, rows


def test_block_pushed_to_target_lowers_D():
    sc = scene()
    s = sim.Simulator(sc)
    # the block's centroid must end 2 cm further along +x than it starts; the pusher's reference is slow
    p = problem(sc, s, lambdas=(0.0, 1.0, 0.0), target_shift=(0.02, 0, 0), tool_tw=reference_twists(0.1))
    tw, rows = _run(p, reference_twists(0.1), 4)
    assert rows[0]["D"] > 0
    assert min(r["D"] for r in rows) < 0.8 * rows[0]["D"]
    assert tw[:, 0, 0].mean() > 0.1                    # it pushes harder


def test_contact_distribution_moves_to_target_lowers_C():
    sc = scene(pusher_z=0.045)
    s = sim.Simulator(sc)
    # target contact region: the upper part of the block's -x face; the pusher starts low
    pts = np.array([[0.07, y, 0.058] for y in np.linspace(0.085, 0.115, 7)])
    p = problem(sc, s, lambdas=(1.0, 0.0, 0.0), contact_points=pts, tool_tw=reference_twists(0.05),
                contact_sigma_m=0.006)
    tw, rows = _run(p, reference_twists(0.05), 4)
    assert rows[0]["C"] > 0
    assert min(r["C"] for r in rows) < rows[0]["C"] - 0.02


def test_energy_term_lowers_work():
    sc = scene()
    s = sim.Simulator(sc)
    p = problem(sc, s, lambdas=(0.0, 0.0, 1.0))
    tw, rows = _run(p, reference_twists(0.15), 3)
    assert rows[0]["E"] > 0
    assert min(r["E"] for r in rows) < rows[0]["E"]


def test_work_is_the_engines():
    """E's work per step is exactly the engine's: -T (f . v + tau . omega)."""
    sc = scene()
    s = sim.Simulator(sc)
    tw = reference_twists(0.15)
    tw[:, 0, 5] = 0.5
    r = s.rollout(tw)
    from psag.ground.losses import work

    W, _ = work(r.wrench[:, [0]], tw, sc.config.step_duration)
    assert np.abs(r.work[:, 0]).max() > 1e-5
    np.testing.assert_allclose(W[:, 0], r.work[:, 0], rtol=2e-3, atol=1e-8)


@pytest.mark.parametrize("k, j", [(0, 0), (2, 0), (1, 2)])
def test_gradient_matches_finite_differences(k, j):
    """d(lambda1 C + lambda2 D)/d twist through the engine's backward against central differences."""
    pts = np.array([[0.07, y, 0.05] for y in np.linspace(0.085, 0.115, 5)])
    sc = scene(pusher_z=0.047)
    s = sim.Simulator(sc)
    p = problem(sc, s, lambdas=(1.0, 1.0, 0.0), contact_points=pts, target_shift=(0.01, 0, 0.0))
    tw0 = reference_twists(0.08)
    tw0[:, 0, 2] = 0.02
    snap = s.snapshot()

    def total(tw):
        s.restore(snap)
        r = s.rollout(tw, record=list(range(STEPS)))
        return p.terms(r, tw, with_grad=False)[0]["total"]

    s.restore(snap)
    r = s.rollout(tw0, grad=True, record=list(range(STEPS)))
    _, sg, direct = p.terms(r, tw0)
    g = s.backward(r, sg).twists + direct

    def f(e):
        tw = tw0.copy()
        tw[k, 0, j] += e
        return total(tw)

    h = 2e-3
    fd = (f(h) - f(-h)) / (2 * h)
    assert abs(g[k, 0, j] - fd) < 0.05 * abs(fd) + 1e-3, (g[k, 0, j], fd)


@pytest.mark.parametrize("lambdas", [(0.0, 1.0, 1.0), (1.0, 0.0, 1.0), (1.0, 1.0, 0.0), (0.0, 0.0, 0.0)])
def test_lambda_zero_variants_run(lambdas):
    pts = np.array([[0.07, 0.1, 0.05]])
    sc = scene()
    s = sim.Simulator(sc)
    p = problem(sc, s, lambdas=lambdas, contact_points=pts)
    tw, rows = _run(p, reference_twists(0.1), 1)
    assert len(rows) == 2 and np.all(np.isfinite(tw))
    assert all(np.isfinite(r["total"]) for r in rows)
