import numpy as np

from psag.robot.hybrid import commanded_position, low_pass
from psag.robot.plan import ToolPlan


def test_equation_2_by_hand():
    p = commanded_position([0.5, 0.1, 0.2], [1.0, 0.0, 6.0], [0.0, 0.0, 4.0], k1=1.0, k2=[0.0, 0.0, 1e-3])
    np.testing.assert_allclose(p, [0.5, 0.1, 0.202])
    p = commanded_position([0.5, 0.1, 0.2], [1.0, 2.0, 6.0], [0.0, 0.0, 4.0], k1=0.9, k2=[1e-3, 1e-3, 1e-3])
    np.testing.assert_allclose(p, [0.451, 0.092, 0.182])


def test_k2_zero_is_position_control_and_offset_is_bounded():
    rng = np.random.default_rng(0)
    for _ in range(20):
        ps, fm, fs = rng.normal(size=(3, 3)) * [[1], [50], [50]]
        np.testing.assert_array_equal(commanded_position(ps, fm, fs, 1.0, [0, 0, 0]), ps)
    p = commanded_position([0, 0, 0], [0, 0, 1e4], [0, 0, 0], 1.0, [0, 0, 1e-3], max_offset=0.02)
    np.testing.assert_allclose(p, [0, 0, 0.02])


def test_low_pass_step_response_is_exponential():
    dt, tau = 2e-3, 0.01
    y = np.zeros(3)
    for _ in range(50):
        y = low_pass(y, [1.0, 2.0, -1.0], dt, tau)
    a = dt / (tau + dt)
    np.testing.assert_allclose(y, np.array([1.0, 2.0, -1.0]) * (1 - (1 - a) ** 50))


def test_plan_interpolates_position_force_and_orientation():
    q0 = [1, 0, 0, 0]
    q1 = [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]  # 90 deg about z
    plan = ToolPlan("pin", np.array([0.0, 1.0]), np.array([[0, 0, 0], [1, 2, 3.0]]), np.array([q0, q1]),
                    np.array([[0, 0, 0], [0, 0, 10.0]]))
    p, q, f = plan.at(0.25)
    np.testing.assert_allclose(p, [0.25, 0.5, 0.75])
    np.testing.assert_allclose(f, [0, 0, 2.5])
    np.testing.assert_allclose(q, [np.cos(np.pi / 16), 0, 0, np.sin(np.pi / 16)], atol=1e-12)
    np.testing.assert_allclose(plan.at(5.0)[0], [1, 2, 3])


def test_plan_refuses_bad_input_naming_it():
    import pytest
    with pytest.raises(ValueError, match="quaternion at sample 1 is not unit norm"):
        ToolPlan("knife", np.array([0.0, 1.0]), np.zeros((2, 3)), np.array([[1, 0, 0, 0], [2, 0, 0, 0.0]]), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="times must be increasing"):
        ToolPlan("knife", np.array([0.0, 0.0]), np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (2, 1)), np.zeros((2, 3)))
