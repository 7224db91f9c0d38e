"""A diverging MPM world ends the rollout where it happened (logs kept) and is recorded as diverged."""
import pytest

pytest.importorskip("pydrake")


def test_divergence_inside_the_cosimulation_is_kept_and_named():
    import psag.sim as sim
    from psag.execute.runner import outcome
    from psag.robot.config import RobotConfig
    from psag.robot.press_stroke import PressStroke
    from psag.robot.rollout import run_rollout
    from psag.robot.scenario import load_scenario

    ps = PressStroke()
    coupling = ps.coupling()

    def blow_up(t, simulator, result):       # what psag.sim raises when the particle state goes non-finite
        if t > 0.02:
            raise sim.SimulationDiverged(simulator.steps_done, simulator.time, "test: non-finite particle state")

    coupling.observer = blow_up
    res = run_rollout(load_scenario("roll_dough"), RobotConfig(), 0.2, mpm=coupling, progress=False, keep_failure=True)
    assert isinstance(res.extra["failure"], sim.SimulationDiverged)
    assert 0.015 < res.extra["failure_time"] < 0.05
    assert res.arms["right"].t[-1] < 0.06                  # the logs end where the world blew up
    status, cause = outcome(res)
    assert status == "diverged" and cause.startswith("diverged: at t = 0.0") and "non-finite particle state" in cause
    with pytest.raises(RuntimeError, match="failed at t = "):
        coupling2 = ps.coupling()
        coupling2.observer = blow_up
        run_rollout(load_scenario("roll_dough"), RobotConfig(), 0.2, mpm=coupling2, progress=False)
