"""Co-simulation of the rolling-pin station with a tiny elastic MPM block (20 cells along x,
about 2900 particles). The plan (p_sim, f_sim) comes from the MPM engine alone; the executed
block is 50 % stiffer than the twin, so pure position control overshoots the planned force and
equation 2's force term has to bring it back."""
import dataclasses

import numpy as np
import pytest

from psag.robot.config import RobotConfig
from psag.robot.ik import DiffIK
from psag.robot.press_stroke import TOOL, PressStroke, execute, twin_plan
from psag.robot.scenario import load_scenario

STIFFER = 1.5


@pytest.fixture(scope="module")
def setup():
    cfg = RobotConfig()
    sc = load_scenario("roll_dough")
    ps = PressStroke(t_stroke=0.4, t_end_hold=0.05)   # shorter than the report's, same path
    plan, raw = twin_plan(ps, sc, cfg, sc.arm("right").start.quat)
    return cfg, sc, ps, plan, raw


@pytest.fixture(scope="module")
def hybrid_run(setup):
    cfg, sc, ps, plan, _ = setup
    return execute(ps, sc, cfg, plan, E=ps.E * STIFFER)


@pytest.fixture(scope="module")
def position_run(setup):
    cfg, sc, ps, plan, _ = setup
    return execute(ps, sc, dataclasses.replace(cfg, k2=(0.0, 0.0, 0.0)), plan, E=ps.E * STIFFER)


def _window(ps, log):
    a, b = ps.stroke_window()
    return (log.t >= a) & (log.t <= b)


def _expected_substeps(cfg, ps, E):
    _, _, dx = ps.box()
    lam_2mu = E * (1 - ps.nu) / ((1 + ps.nu) * (1 - 2 * ps.nu))
    dt_cfl = 0.45 * dx / np.sqrt(lam_2mu / ps.density)     # CFL 0.45 (psag.sim.CFL) on the P-wave speed
    return int(np.ceil(cfg.control_dt / min(cfg.mpm_dt_max, dt_cfl) - 1e-9))


def test_substeps_follow_from_drake_and_mpm_time_steps(setup, hybrid_run):
    cfg, sc, ps, plan, raw = setup
    assert raw["substeps"] == _expected_substeps(cfg, ps, ps.E)
    assert hybrid_run.mpm_substeps == _expected_substeps(cfg, ps, ps.E * STIFFER)


def test_hybrid_control_holds_the_planned_force_within_10_percent_while_stroking(setup, hybrid_run):
    cfg, sc, ps, plan, _ = setup
    log = hybrid_run.arms["right"]
    m = _window(ps, log)
    f_meas, f_sim = log.wrench_measured[m, 2].mean(), log.f_sim[m, 2].mean()
    assert f_sim > 1.0  # the plan does press on the block
    assert abs(f_meas - f_sim) / f_sim < 0.10, (f_meas, f_sim)
    # It follows the sliding path: along the stroke (x) and across it (y) within 2 mm.
    assert np.abs(log.tool_pos[m, :2] - log.p_sim[m, :2]).max() < 2e-3
    assert log.tool_pos[m, 0].max() - log.tool_pos[m, 0].min() > 0.8 * (ps.x_end - ps.x_start) * 5 / 6
    assert not hybrid_run.stops["right"].stopped


def test_k2_zero_reduces_to_pure_position_control(setup, position_run, hybrid_run):
    cfg, sc, ps, plan, _ = setup
    log = position_run.arms["right"]
    # The commanded position is the plan itself (z exactly; x within one control period of lag).
    # (The controller's first update is at t = control_dt; a log sample shows the updates before it.)
    np.testing.assert_array_equal(log.p_cmd[2:, 1:], np.array([plan.at(t - cfg.control_dt)[0] for t in log.t[2:]])[:, 1:])
    # Reference: differential IK of the plan alone, no force anywhere, gives the same joint targets.
    d = DiffIK(sc, "right", cfg)
    q = np.array(sc.arm("right").q0)
    ref = [q, q]
    for k in range(1, len(log.t) - 1):
        q, _, _ = d.step(q, plan.at(k * cfg.control_dt)[:2])
        ref.append(q)
    np.testing.assert_allclose(log.q_desired, np.array(ref), atol=1e-9)
    # The tool tracks the plan; the stiffer block then pushes back harder than planned,
    # more than under hybrid control.
    m = _window(ps, log)
    assert np.abs(log.tool_pos[m] - log.p_sim[m]).max() < 2e-3
    err_pos = abs(log.wrench_measured[m, 2].mean() / log.f_sim[m, 2].mean() - 1)
    hl = hybrid_run.arms["right"]
    err_hyb = abs(hl.wrench_measured[m, 2].mean() / hl.f_sim[m, 2].mean() - 1)
    assert err_pos > 0.10 and err_hyb < 0.5 * err_pos, (err_pos, err_hyb)


def test_sensor_reading_matches_the_engine_wrench(hybrid_run):
    log = hybrid_run.arms["right"]
    m = log.t > 0.05   # after the first exchange (no engine wrench exists before it)
    fe, fm = log.wrench_engine[m], log.wrench_measured[m]
    assert np.abs(fe[:, 2]).max() > 2.0
    # Force: within 2 % of the largest engine force at every sample; torque within 1 mN m.
    assert np.abs(fm[:, :3] - fe[:, :3]).max() < 0.02 * np.abs(fe[:, :3]).max()
    assert np.abs(fm[:, 3:] - fe[:, 3:]).max() < 1e-3


def test_force_limit_stops_backs_off_and_reports(setup):
    cfg, sc, ps, plan, _ = setup
    limit = 1.5
    r = execute(dataclasses.replace(ps, t_settle=0.0, t_stroke=0.05, t_end_hold=0.1), sc,
                dataclasses.replace(cfg, force_limit=limit), plan, E=ps.E * STIFFER)
    rep = r.stops["right"]
    log = r.arms["right"]
    assert rep.stopped and np.linalg.norm(rep.force) > limit and "force limit" in rep.message()
    k = np.searchsorted(log.t, rep.time)
    assert rep.time > 0.1  # the pin meets the block about 0.1 s into the descent
    assert np.all(log.stopped[k + 1:]) and not np.any(log.stopped[:k - 1])
    assert np.linalg.norm(log.wrench_measured[1:k - 1, :3], axis=1).max() <= limit
    # Before the stop the force grew through the limit; afterwards the arm backs off: the tool
    # rises and the contact force falls below the limit and stays there.
    later = log.t > rep.time + 0.1
    assert later.any()
    assert log.tool_pos[later, 2].min() > log.tool_pos[k, 2] + 2e-3
    assert np.linalg.norm(log.wrench_measured[later, :3], axis=1).max() < limit


def test_stiff_material_raises_the_substeps_to_its_cfl_limit(setup):
    cfg, sc, ps, plan, raw = setup
    stiff = 1.0e6   # CFL dt ~1.8e-4 s at this dx: below robot.mpm_dt_max, so it decides
    conf = ps.coupling(stiff).sim_config(cfg)
    assert conf.substeps == _expected_substeps(cfg, ps, stiff) > cfg.control_dt / cfg.mpm_dt_max
    assert abs(conf.substeps * conf.dt - cfg.control_dt) < 1e-15
