"""The trial's MPM world lies in the cell where the spec and transfer.cell.scene_origin put it."""
import dataclasses

import numpy as np
import pytest

from psag.corpus.scene import build_objects, load_spec
from psag.execute.config import ExecuteConfig, WorldSim
from psag.execute.trials import draw_variation, varied_spec
from psag.execute.world import build_test_world, drake_scenario, in_cell, thickened_tools
from psag.geometry import apply

CFG = ExecuteConfig(sim=WorldSim(res=14, particles=600))


def test_particles_and_colliders_sit_at_the_scene_origin_in_the_cell():
    spec = varied_spec(load_spec("test/cutting_vegetable_tomato"), draw_variation(CFG, 1))
    a = build_test_world(spec, CFG, (0.5, 0.0, 0.0), seed=0)
    b = build_test_world(spec, CFG, (0.45, 0.07, 0.01), seed=0)
    xa, xb = a.bodies[0].points, b.bodies[0].points
    np.testing.assert_allclose(xb - xa, np.broadcast_to([-0.05, 0.07, 0.01], xa.shape), atol=1e-6)
    # every particle inside the tomato's own mesh box, placed at its varied pose in the cell
    o = spec.object("tomato")
    mesh = build_objects(spec, 0)["tomato"].mesh
    lo, hi = np.asarray(mesh.get_min_bound()), np.asarray(mesh.get_max_bound())
    T = a.cell_from_table @ o.pose
    local = apply(np.linalg.inv(T), xa.astype(float))
    assert np.all(local >= lo - 1e-6) and np.all(local <= hi + 1e-6)
    assert np.linalg.norm(local.mean(0)[:2]) < 0.1 * (hi - lo).max()      # centred on the object
    board = next(c for c in a.static if c.name == "board")
    np.testing.assert_allclose(board.pos, np.add(spec.object("board").pos, (0.5, 0.0, 0.0)), atol=1e-12)
    assert a.supports == {"board": pytest.approx(0.015)}
    assert not any(c.kinematic for c in a.static)                       # the scene's knife is the robot's now
    # the MPM box holds the material
    assert np.all(xa > np.asarray(a.box_lo)) and np.all(xa < np.asarray(a.box_hi))


def test_the_liquid_goes_into_the_robots_carton_at_its_start_pose():
    from psag.robot.scenario import load_scenario
    from psag.geometry import pose_matrix, quat_euler_deg

    spec = varied_spec(load_spec("test/pouring_liquid_tall_cup"), draw_variation(CFG, 2))
    scenario = load_scenario("pour_liquid")
    X = pose_matrix((0.45, -0.08, 0.25), quat_euler_deg((0, 0, 30)))
    w = build_test_world(spec, dataclasses.replace(CFG, sim=WorldSim(res=24, particles=600)), (0.5, 0.0, 0.0), seed=0,
                         scenario=scenario, tool_start={"carton": X})
    assert w.res > 24 and (np.max(np.subtract(w.box_hi, w.box_lo)) / w.res) == pytest.approx(w.world.dx)
    cup = scenario.tool("carton").shapes[0]
    r, h, wall = cup.dim("radius"), cup.dim("half_height"), cup.dim("wall")
    local = apply(np.linalg.inv(X), w.bodies[0].points.astype(float))
    assert np.all(np.hypot(local[:, 0], local[:, 1]) <= r - wall)
    assert local[:, 2].min() == pytest.approx(-h + wall + w.spacing / 2, abs=1e-6)
    assert w.moved_filling["water"]["particles"] == len(local)
    assert w.obstacle is None and {c.name for c in w.static} >= {"cup", "table"}
    assert np.all(w.bodies[0].points > np.asarray(w.box_lo)) and np.all(w.bodies[0].points < np.asarray(w.box_hi))


def test_drake_scenario_takes_the_scenes_board_and_the_programs_start():
    from psag.robot.scenario import load_scenario

    spec = varied_spec(load_spec("test/cutting_vegetable_banana"), draw_variation(CFG, 4))
    cell = in_cell(spec, (0.5, 0.0, 0.0), 0.0)
    base = load_scenario("cut_vegetable")
    q = {"right": np.asarray(base.arm("right").q0) + np.linspace(0.01, 0.07, 7)}   # within the limits
    sc = drake_scenario(base, cell, q)
    boards = [f for f in sc.fixtures if f.name == "board"]
    assert len(boards) == 1 and np.allclose(boards[0].pose.pos, cell.object("board").pos)
    assert boards[0].shapes[0].dim("half_extents") == pytest.approx((0.15, 0.09, 0.0075))
    assert sc.arm("right").q0 == pytest.approx(tuple(q["right"])) and sc.arm("left").q0 == base.arm("left").q0
    thick = thickened_tools(sc, ["knife"], dx=0.007)
    assert min(thick.tool("knife").shapes[0].dim("half_extents")) == pytest.approx(0.007)   # 2 cells thick
    assert thick.tool("knife").shapes[1].dim("half_extents") == base.tool("knife").shapes[1].dim("half_extents")


def test_avocado_world_keeps_pit_and_holder_static_and_names_the_obstacle():
    spec = varied_spec(load_spec("test/cutting_avocado_firm"), draw_variation(CFG, 0))
    w = build_test_world(spec, dataclasses.replace(CFG, sim=WorldSim(res=16, particles=800)), (0.5, 0.0, 0.0), seed=0)
    assert w.obstacle == "pit" and {c.name for c in w.static} == {"pit", "left_hand"}
    pit = next(c for c in w.static if c.name == "pit")
    np.testing.assert_allclose(pit.pos, np.add(spec.object("pit").pos, (0.5, 0.0, 0.0)), atol=1e-12)
    # no flesh inside the pit
    r = np.linalg.norm(w.bodies[0].points - np.asarray(pit.pos), axis=1)
    assert r.min() >= 0.015 - 1e-6


def test_tool_to_obstacle_distance_matches_the_analytic_gap():
    import psag.sim as sim
    from psag.execute.observe import inside_points, min_sdf

    blade = (sim.Shape.box((0.07, 0.001, 0.03)),)
    pts = inside_points(blade, 0.002)
    pit = (sim.Shape.sphere(0.02),)
    for z in (0.1, 0.06, 0.045):        # above the pit (gap 5 cm, 1 cm) and cutting into it (-0.5 cm)
        d = min_sdf(pit, (0.3, 0.0, 0.1), (1, 0, 0, 0), pts + [0.3, 0.0, 0.1 + z]).min()
        assert d == pytest.approx(z - 0.03 - 0.02, abs=0.0021)
