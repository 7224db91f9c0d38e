"""Equation 2 as the paper writes it: the force correction lies along the current contact's normal."""
import numpy as np
import pytest

from psag.robot.hybrid import commanded_position
from psag.robot.plan import ToolPlan


def _tilted(deg_x: float, deg_y: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation
    return Rotation.from_euler("xy", [deg_x, deg_y], degrees=True).apply([0.0, 0.0, 1.0])


def test_correction_is_k2_n_nT_force_excess_along_a_tilted_normal():
    n = _tilted(30.0, -20.0)
    p_sim, f_meas, f_sim = np.array([0.5, 0.0, 0.1]), np.array([3.0, -2.0, 9.0]), np.array([0.0, 0.0, 4.0])
    k2 = 2e-3
    p = commanded_position(p_sim, f_meas, f_sim, 1.0, k2, normal=n)
    expected = p_sim + k2 * np.outer(n, n) @ (f_meas - f_sim)        # the paper's form, written out
    np.testing.assert_allclose(p, expected, atol=1e-15)
    offset = p - p_sim
    assert np.linalg.norm(np.cross(offset, n)) < 1e-15                # parallel to n
    # a force excess perpendicular to n moves nothing
    perp = np.cross(n, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(commanded_position(p_sim, f_sim + 50 * perp, f_sim, 1.0, k2, normal=n), p_sim, atol=1e-15)
    # a zero normal (no planned contact) is no correction; the length bound keeps the direction
    np.testing.assert_array_equal(commanded_position(p_sim, f_meas, f_sim, 1.0, k2, normal=np.zeros(3)), p_sim)
    big = commanded_position(p_sim, f_sim + 1e4 * n, f_sim, 1.0, k2, max_offset=0.01, normal=n)
    np.testing.assert_allclose(big - p_sim, 0.01 * n, atol=1e-12)


def test_without_a_normal_the_per_axis_form_is_unchanged():
    p = commanded_position([0.5, 0.1, 0.2], [1.0, 0.0, 6.0], [0.0, 0.0, 4.0], k1=1.0, k2=[0.0, 0.0, 1e-3])
    np.testing.assert_allclose(p, [0.5, 0.1, 0.202])


def test_plan_normal_is_held_per_sample_and_checked():
    t = np.array([0.0, 1.0, 2.0])
    n = np.array([[0, 0, 1.0], _tilted(45, 0), [0, 0, 0]])
    plan = ToolPlan("knife", t, np.zeros((3, 3)), np.tile([1.0, 0, 0, 0], (3, 1)), np.zeros((3, 3)), normal=n)
    np.testing.assert_array_equal(plan.normal_at(0.5), n[0])
    np.testing.assert_array_equal(plan.normal_at(1.0), n[1])
    np.testing.assert_array_equal(plan.normal_at(9.0), n[2])
    assert ToolPlan.hold("knife", [0, 0, 0], [1, 0, 0, 0]).normal_at(0.3) is None
    with pytest.raises(ValueError, match="normal at sample 0 is neither unit nor zero"):
        ToolPlan("knife", t, np.zeros((3, 3)), np.tile([1.0, 0, 0, 0], (3, 1)), np.zeros((3, 3)), normal=2 * n)


def test_the_controller_commands_along_the_plans_tilted_normal():
    """One update of the Drake controller with a constant measured force: p_cmd - p_sim is k2 n n^T df."""
    pytest.importorskip("pydrake")
    from pydrake.systems.framework import DiagramBuilder
    from psag.robot.config import RobotConfig
    from psag.robot.hybrid import make_hybrid_controller
    from psag.robot.ik import DiffIK
    from psag.robot.scenario import load_scenario

    scenario = load_scenario("cut_vegetable")
    cfg = RobotConfig(k2=(2e-3, 2e-3, 2e-3))
    arm = scenario.arm_holding("knife")
    X = DiffIK(scenario, arm.name, cfg).tool_pose(np.asarray(arm.q0))
    p0, q0 = X.translation(), X.rotation().ToQuaternion().wxyz()
    n = _tilted(0.0, 35.0)
    plan = ToolPlan("knife", np.array([0.0, 1.0]), np.array([p0, p0]), np.array([q0, q0]), np.zeros((2, 3)),
                    normal=np.array([n, n]))
    ctrl = make_hybrid_controller(scenario, arm.name, plan, cfg, arm.q0)
    b = DiagramBuilder()
    b.AddSystem(ctrl)
    b.ExportInput(ctrl.GetInputPort("measured_wrench"), "w")
    b.ExportInput(ctrl.GetInputPort("arm_state"), "x")
    d = b.Build()
    ctx = d.CreateDefaultContext()
    f = np.array([4.0, -3.0, 10.0])
    d.get_input_port(0).FixValue(ctx, np.r_[f, 0, 0, 0])
    d.get_input_port(1).FixValue(ctx, np.r_[arm.q0, np.zeros(7)])
    cctx = ctrl.GetMyContextFromRoot(ctx)
    from pydrake.systems.analysis import Simulator
    sim = Simulator(d, ctx)
    sim.AdvanceTo(cfg.control_dt * 1.5)
    p_cmd = ctrl.GetOutputPort("commanded_position").Eval(cctx)
    f_filt = ctrl.GetOutputPort("filtered_force").Eval(cctx)
    np.testing.assert_allclose(p_cmd - p0, 2e-3 * n * (n @ f_filt), atol=1e-12)
    assert np.linalg.norm(p_cmd - p0) > 1e-4 and np.linalg.norm(np.cross(p_cmd - p0, n)) < 1e-12
