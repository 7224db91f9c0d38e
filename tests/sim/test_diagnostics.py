"""A diverging state is caught at its step and named with its likely cause."""
import numpy as np
import pytest

import psag.sim as sim
from tests.sim.builders import block


def test_too_large_time_step_for_the_stiffness_is_reported(small_box):
    cfg = sim.SimConfig(**small_box, dt=2e-3, substeps=10)
    stiff = sim.Material("steel_like", "elastic", density=1000.0, E=5e7, nu=0.3)
    s = sim.Simulator(sim.Scene(cfg, [block("b", stiff, (0.02, 0.02, 0.02), (0.1, 0.1, 0.06), cfg.dx)]))
    with pytest.raises(sim.SimulationDiverged) as err:
        for _ in range(50):
            s.step()
    assert "time step too large" in err.value.cause and "steel_like" in err.value.cause
    assert 0 <= err.value.step < 50


def test_too_fast_tool_is_reported(small_box):
    cfg = sim.SimConfig(**small_box, dt=2e-4, substeps=10)
    dough = block("dough", sim.material("dough"), (0.04, 0.04, 0.02), (0.1, 0.1, 0.05), cfg.dx)
    bat = sim.Collider("bat", [sim.Shape.box((0.01, 0.06, 0.03))], pos=(0.03, 0.1, 0.06))
    s = sim.Simulator(sim.Scene(cfg, [dough], [bat]))
    with pytest.raises(sim.SimulationDiverged) as err:
        for _ in range(20):
            s.step([[80.0, 0, 0, 0, 0, 0]])
    assert "tool speed too high" in err.value.cause and "'bat'" in err.value.cause


def test_bad_inputs_get_clear_errors(small_box):
    cfg = sim.SimConfig(**small_box)
    b = block("b", sim.material("jelly"), (0.02, 0.02, 0.02), (0.1, 0.1, 0.1), cfg.dx)
    knife = sim.Collider("knife", [sim.Shape.box((0.005, 0.03, 0.02))], pos=(0.1, 0.1, 0.15))
    s = sim.Simulator(sim.Scene(cfg, [b], [knife]))
    with pytest.raises(ValueError, match="non-finite twist"):
        s.step([[np.nan, 0, 0, 0, 0, 0]])
    with pytest.raises(ValueError, match=r"expected shape \(1, 6\)"):
        s.step(np.zeros((2, 6)))
    with pytest.raises(ValueError, match="outside the simulated box"):
        sim.Scene(cfg, [block("far", sim.material("jelly"), (0.02, 0.02, 0.02), (0.19, 0.1, 0.1), cfg.dx)])
    with pytest.raises(ValueError, match="non-finite particle positions"):
        sim.ParticleBody("nan", sim.material("jelly"), np.full((4, 3), np.nan))
    with pytest.raises(ValueError, match="thinner than 1.5 grid cells"):
        sim.Simulator(sim.Scene(cfg, [b], [sim.Collider("cup", [sim.Shape.cup(0.05, 0.04, 0.005)], pos=(0.1, 0.1, 0.05))]))
    with pytest.raises(KeyError, match="unknown material preset"):
        sim.material("granite")
    with pytest.raises(ValueError, match="nu must lie"):
        sim.material("dough", nu=0.5)


def test_nan_state_is_caught_at_the_step_it_appears(small_box):
    cfg = sim.SimConfig(**small_box, dt=2e-4, substeps=5)
    s = sim.Simulator(sim.Scene(cfg, [block("b", sim.material("jelly"), (0.02, 0.02, 0.02), (0.1, 0.1, 0.06), cfg.dx)]))
    s.step()
    v = s.state().v.copy()
    v[0] = np.nan
    s._states[0].v.assign(v)
    with pytest.raises(sim.SimulationDiverged) as err:
        s.step()
    assert err.value.step == 1 and "NaN" in str(err.value)
