import logging

import numpy as np
import pytest

from psag.robot.config import RobotConfig
from psag.robot.records import read_rollout, write_rollout
from psag.robot.rollout import run_rollout
from psag.robot.scenario import list_scenarios, load_scenario


@pytest.mark.parametrize("name", list_scenarios())
def test_every_scenario_builds_and_simulates_one_second_cleanly(name):
    # Expectation: with exact gravity compensation and no contact, every arm holds its start
    # configuration and the sensors read no environment wrench.
    r = run_rollout(load_scenario(name), RobotConfig(), 1.0, progress=False)
    assert len(r.arms) == 2
    for log in r.arms.values():
        assert np.all(np.isfinite(log.q))
        assert np.abs(log.q - log.q[0]).max() < 1e-4
        if log.wrench_measured is not None:
            assert np.abs(log.wrench_measured[1:]).max() < 1e-3
    assert not any(s.stopped for s in r.stops.values())


class ConstantWrenchWorld:
    """Stands in for the MPM world: applies one known wrench to a tool body, at its origin."""

    def __init__(self, tool, wrench):
        self.tool, self.wrench, self.substeps = tool, np.asarray(wrench, float), None

    def add_to(self, builder, station):
        from pydrake.common.value import AbstractValue
        from pydrake.multibody.math import SpatialForce
        from pydrake.multibody.plant import ExternallyAppliedSpatialForce
        from pydrake.systems.framework import LeafSystem

        body = station.arm_of_tool(self.tool).tool_body
        w = self.wrench

        class World(LeafSystem):
            def __init__(self):
                super().__init__()
                F = ExternallyAppliedSpatialForce()
                F.body_index, F.p_BoBq_B, F.F_Bq_W = body.index(), np.zeros(3), SpatialForce(w[3:], w[:3])
                self.DeclareAbstractOutputPort("spatial_forces", lambda: AbstractValue.Make([F]),
                                               lambda c, o: o.set_value([F]))
                self.DeclareVectorOutputPort("engine_wrench", 6, lambda c, o: o.SetFromVector(w))

            def tool_slot(self, tool):
                return 0

        sys = builder.AddSystem(World())
        builder.Connect(sys.GetOutputPort("spatial_forces"), station.plant.get_applied_spatial_force_input_port())
        return sys


def test_sensor_reads_a_known_wrench_through_the_weld(tmp_path):
    # A known wrench applied to the knife must come back from the weld's reaction force
    # (after gravity/inertia compensation), at steady state, while the arm holds against it.
    wrench = [2.0, -1.5, 4.0, 0.05, 0.1, -0.08]
    r = run_rollout(load_scenario("cut_vegetable"), RobotConfig(), 0.6, mpm=ConstantWrenchWorld("knife", wrench),
                    progress=False)
    log = r.arms["right"]
    late = log.t > 0.4
    np.testing.assert_allclose(log.wrench_measured[late].mean(0), wrench, atol=2e-3)
    np.testing.assert_allclose(log.wrench_engine[late], np.repeat([wrench], late.sum(), 0))
    # Records round trip through the versioned Parquet contract.
    table = read_rollout(write_rollout(r, tmp_path / "rollout.parquet"))
    import pyarrow.compute as pc
    right = table.filter(pc.equal(table["arm"], "right"))
    np.testing.assert_allclose(np.array(right["wrench_measured"].to_pylist()), log.wrench_measured)
    assert table.num_rows == sum(len(a.t) for a in r.arms.values())


def test_meshcat_recording_is_a_self_contained_page(tmp_path, caplog):
    out = tmp_path / "rec.html"
    with caplog.at_level(logging.INFO):
        r = run_rollout(load_scenario("slice_pizza"), RobotConfig(), 0.1, meshcat_html=str(out), progress=False)
    # Meshcat's noise (the server address, the Panda meshes' missing .mtl files) stays out of the log.
    noise = [m for m in caplog.messages if m.startswith("Meshcat listening") or "no materials" in m]
    assert not noise, noise
    text = out.read_text()
    assert r.meshcat_html == str(out)
    assert text.lstrip().lower().startswith("<!doctype html") or "<html" in text[:500].lower()
    # Self-contained: no external scripts; it carries the scene and the recorded animation.
    assert "<script src=" not in text
    assert text.count("set_object") >= 10 and "set_animation" in text


@pytest.mark.parametrize("name", list_scenarios())
def test_every_scenario_cosimulates_with_its_mpm_objects(name):
    # Coarse MPM world of the task's objects (24 cells): the coupled run stays finite, the arms
    # hold their start, and each sensor reads what the engine applies to its tool.
    from psag.robot.cosim import scenario_coupling
    r = run_rollout(load_scenario(name), RobotConfig(), 0.2, mpm=scenario_coupling(load_scenario(name)),
                    progress=False)
    assert r.mpm_substeps >= 1
    for log in r.arms.values():
        assert np.all(np.isfinite(log.q)) and np.abs(log.q - log.q[0]).max() < 0.05
        if log.wrench_engine is not None:
            late = log.t > 0.05
            assert np.all(np.isfinite(log.wrench_engine))
            assert np.abs(log.wrench_measured[late] - log.wrench_engine[late]).max() < 1e-3


def test_avocado_holder_carries_the_avocado_weight():
    # Ground truth: at rest, the holder carries the whole weight of the material in it, m g,
    # with m from the particles' volume and density; the sensor must read it.
    from psag.robot.cosim import scenario_coupling
    sc = load_scenario("cut_avocado")
    c = scenario_coupling(sc)
    r = run_rollout(sc, RobotConfig(), 0.5, mpm=c, progress=False)
    weight = sum(b.mass for b in c.carved_bodies) * 9.81
    log = r.arms["left"]
    late = log.t > 0.35
    np.testing.assert_allclose(log.wrench_measured[late, 2].mean(), -weight, rtol=0.03)
    assert np.abs(log.wrench_measured[late, :2]).max() < 0.03 * weight


def test_a_diverging_mpm_world_is_reported_with_scenario_and_time():
    # Material thrown at 300 m/s crosses cells per substep: the engine raises; the error must say
    # which rollout and when.
    import psag.sim as sim
    from psag.robot.cosim import scenario_coupling
    sc = load_scenario("roll_dough")
    c = scenario_coupling(sc)
    c.bodies = [sim.ParticleBody(b.name, b.material, b.points, (0.0, 0.0, -300.0), b.particle_volume)
                for b in c.bodies]
    with pytest.raises(RuntimeError, match=r"rollout of roll_dough failed at t = .* SimulationDiverged"):
        run_rollout(sc, RobotConfig(), 0.1, mpm=c, progress=False)
