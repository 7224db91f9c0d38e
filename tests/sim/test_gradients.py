"""Gradients of the checkpointed backward pass against central finite differences."""
import numpy as np
import pytest

import psag.sim as sim

T, SUBSTEPS, SEGMENT = 5, 50, 64  # 250 substeps in 4 checkpoint segments


def _scene(E=2e4, ys=1000.0, z0=0.1):
    cfg = sim.SimConfig(box_lo=(0, 0, 0), box_hi=(0.2, 0.2, 0.2), res=20, dt=2e-4, substeps=SUBSTEPS)
    dough = sim.ParticleBody.fill("dough", sim.material("dough", E=E, yield_stress=ys), [sim.Shape.box((0.03, 0.03, 0.02))],
                                  pos=(0.1, 0.1, 0.05), spacing=cfg.dx / 2, seed=1)
    # a broad press: the grid contact alone holds the material out, so the loss is smooth
    press = sim.Collider("press", [sim.Shape.box((0.05, 0.05, 0.03))], pos=(0.1, 0.1, z0), friction=0.3, push_out=False)
    return sim.Scene(cfg, [dough], [press])


TWISTS = np.zeros((T, 1, 6))
TWISTS[:, 0, 0], TWISTS[:, 0, 2] = 0.05, -0.3  # press down while sliding: contact and yield
WEIGHTS = np.random.default_rng(0).normal(size=(1155, 3)).astype(np.float32)


def _loss(twists=TWISTS, **kw):
    s = sim.Simulator(_scene(**kw))
    r = s.rollout(twists, record=[2, T - 1])
    w = WEIGHTS[: s.n]
    # final and intermediate states both enter the loss
    return float((w * r.states[T - 1].x).sum() + 0.5 * (w * r.states[2].x).sum())


@pytest.fixture(scope="module")
def grads():
    s = sim.Simulator(_scene())
    # two checkpoints in memory, the other two spilled to disk: both paths are exercised
    r = s.rollout(TWISTS, grad=True, record=[2, T - 1], segment=SEGMENT, keep_in_memory=2)
    assert r.wrench[:, 0, 2].max() > 1.0  # the press really loads the dough
    w = WEIGHTS[: s.n]
    return s.backward(r, {T - 1: {"x": w}, 2: {"x": 0.5 * w}})


def _central(f, x0, h):
    # central differences with one Richardson step (h and h/2) to cancel the O(h^2) term
    d = lambda e: (f(x0 + e) - f(x0 - e)) / (2 * e)
    return (4 * d(h / 2) - d(h)) / 3


def _close(ad, fd):
    assert abs(ad - fd) < 1e-2 * abs(fd), (ad, fd)


@pytest.mark.parametrize("k, j", [(0, 2), (2, 0), (4, 2)])
def test_twist_gradient(grads, k, j):
    def f(e):
        tw = TWISTS.copy()
        tw[k, 0, j] += e - 0.0
        return _loss(tw)
    _close(grads.twists[k, 0, j], _central(lambda x: f(x), 0.0, 2e-3))


def test_initial_tool_pose_gradient(grads):
    _close(grads.initial_pose["press"][2], _central(lambda z: _loss(z0=z), 0.1, 4e-4))


def test_young_modulus_gradient(grads):
    _close(grads.material["dough"]["E"], _central(lambda E: _loss(E=E), 2e4, 400.0))


def test_yield_stress_gradient(grads):
    _close(grads.material["dough"]["yield_stress"], _central(lambda y: _loss(ys=y), 1000.0, 20.0))
