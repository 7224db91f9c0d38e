"""CUDA graph replay against launching kernel by kernel: same states, wrenches and gradients.
Runs where warp sees a CUDA device (skipped on CPU-only machines)."""
import numpy as np
import pytest

import psag.sim as sim
from psag.sim.init import ensure_warp

ensure_warp()
import warp as wp  # noqa: E402

pytestmark = pytest.mark.skipif(not wp.get_cuda_device_count(), reason="no CUDA device")

T, SUBSTEPS = 4, 10


def _scene():
    cfg = sim.SimConfig(box_lo=(0, 0, 0), box_hi=(0.2, 0.2, 0.2), res=20, dt=2e-4, substeps=SUBSTEPS)
    dough = sim.ParticleBody.fill("dough", sim.material("dough"), [sim.Shape.box((0.03, 0.03, 0.02))],
                                  pos=(0.1, 0.1, 0.05), spacing=cfg.dx / 2, seed=1)
    knife = sim.Collider("knife", [sim.Shape.box((0.002, 0.05, 0.03))], pos=(0.1, 0.1, 0.1), friction=0.3)
    return sim.Scene(cfg, [dough], [knife])


TWISTS = np.zeros((T, 1, 6))
TWISTS[:, 0, 2] = -0.5


def _run(graphs: bool):
    s = sim.Simulator(_scene(), device="cuda:0", cuda_graphs=graphs)
    assert s.cuda_graphs == graphs
    plain = s.rollout(TWISTS)
    s2 = sim.Simulator(_scene(), device="cuda:0", cuda_graphs=graphs)
    r = s2.rollout(TWISTS, grad=True, segment=15)  # segments cut through action steps
    w = np.random.default_rng(0).normal(size=(s2.n, 3)).astype(np.float32)
    return plain, r, s2.backward(r, {T - 1: {"x": w}})


def test_graph_replay_matches_kernel_launches():
    (p1, r1, g1), (p0, r0, g0) = _run(True), _run(False)
    # GPU atomics add in no fixed order, so two runs of either kind differ in the last bits
    for x in (p1.states[T - 1].x, r1.states[T - 1].x):
        np.testing.assert_allclose(x, p0.states[T - 1].x, atol=1e-5)
    assert np.abs(p0.wrench[:, 0, 2]).max() > 0.1  # the knife loads the dough
    np.testing.assert_allclose(p1.wrench, p0.wrench, rtol=1e-3, atol=1e-3 * np.abs(p0.wrench).max())
    np.testing.assert_allclose(g1.twists, g0.twists, rtol=1e-3, atol=1e-3 * np.abs(g0.twists).max())
