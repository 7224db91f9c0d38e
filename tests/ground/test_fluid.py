"""A fluid twin's gradients: the engine's presets give water and cola a Coulomb coefficient of
zero, so a contact's friction mass is exactly zero there; its gradient must stay finite (the ci
pouring_liquid twin's backward was NaN: the contact took the square root of that zero)."""
import numpy as np

import psag.sim as sim
from psag.ground.config import GroundConfig
from psag.ground.optimize import Goal, Problem
from psag.ground.reference import pose_matrix
from psag.ground.twin import Twin, TwinCollider

STEPS = 2


def _problem(material: str):
    cfg = sim.SimConfig(box_lo=(0, 0, 0), box_hi=(0.2, 0.2, 0.2), res=16, dt=1e-3, substeps=40)
    # bulk modulus lowered to a sound speed of 5 m/s, as the twin does (ground.fluid_sound_speed)
    water = sim.ParticleBody.fill("liquid", sim.material(material, E=2.5e4), [sim.Shape.box((0.03, 0.03, 0.02))],
                                  pos=(0.1, 0.1, 0.062), spacing=cfg.dx / 2, seed=0)
    col = sim.Collider("carton", [sim.Shape.box((0.01, 0.04, 0.03))], pos=(0.057, 0.1, 0.07), friction=0.5)
    sc = sim.Scene(cfg, [water], [col])
    s = sim.Simulator(sc)
    twin = Twin("pour_test", sc, 0.0, {"liquid": material}, {"carton": TwinCollider("carton", True, col)},
                ["carton"], 1.0)
    tw = np.zeros((STEPS, 1, 6))
    tw[:, 0, 0] = 0.15                       # the box moves into the liquid
    T = cfg.step_duration
    refs = np.stack([pose_matrix(np.asarray(col.pos) + T * tw[: k + 1, 0, :3].sum(0), col.quat)
                     for k in range(STEPS)])[None]
    pts = np.array([[0.07, 0.1, 0.07], [0.07, 0.09, 0.06]])
    goal = Goal(0, np.arange(STEPS), [("carton", "liquid", pts)], None, True)
    p = Problem(twin, s, GroundConfig(), goal, refs, {"liquid": np.tile([0.12, 0.1, 0.05], (STEPS, 1))}, {})
    return s, p, tw


def _gradient(s, p, tw):
    r = s.rollout(tw, grad=True, record=list(range(STEPS)))
    _, sg, direct = p.terms(r, tw)
    return s.backward(r, sg).twists + direct


def test_water_contact_gradient_is_finite_and_matches_finite_differences():
    assert sim.material("water").friction == 0.0        # the preset this case is about
    s, p, tw = _problem("water")
    snap = s.snapshot()
    g = _gradient(s, p, tw)
    assert np.all(np.isfinite(g))

    def total(e):
        t = tw.copy()
        t[0, 0, 2] += e
        s.restore(snap)
        return p.terms(s.rollout(t, record=list(range(STEPS))), t, with_grad=False)[0]["total"]

    h = 2e-3
    fd = (total(h) - total(-h)) / (2 * h)
    assert abs(fd) > 0.1                                # the loss depends on the push
    assert abs(g[0, 0, 2] - fd) < 0.1 * abs(fd), (g[0, 0, 2], fd)


def test_fluid_with_friction_gradient_is_finite():
    """yogurt's coefficient is not zero: the square root stays away from its singular point."""
    assert np.all(np.isfinite(_gradient(*_problem("yogurt"))))
