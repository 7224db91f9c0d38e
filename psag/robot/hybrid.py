"""The hybrid motion-force controller of equation 2 (PSAG-to-Real Transfer):

    p_cmd = k1 * p_sim + k2 * n n^T (f_measured - f_sim)

with n the current contact's normal (the plan's per-sample `normal`, from the PSAG): the position
yields only along the contact's force direction. A plan without normals keeps the per-world-axis
form p_cmd = k1 * p_sim + k2 * (f_measured - f_sim), k2 one gain per axis.

tracked through differential IK and the arm's joint-space PD (inverse-dynamics) controller; where
the plan carries the program's joints, the differential IK keeps the arm's self-motion near them
(the program's branch), and a tool round about an axis (plan.free_axis) is not turned about it.
Forces are those exerted by the material on the tool (world frame), so with k2 > 0 the tool
yields (moves along the excess force) when it meets more resistance than the plan expected.
Above the force limit the arm stops: it backs off along the measured force and holds there,
and the controller reports when and at which force it stopped.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from psag.robot.config import RobotConfig
from psag.robot.plan import ToolPlan


def commanded_position(p_sim, f_measured, f_sim, k1: float, k2, max_offset: float = np.inf,
                       normal=None) -> np.ndarray:
    """Equation 2. With `normal` (unit, or zero where no contact is planned) the correction is
    n n^T (k2 * (f_measured - f_sim)), along n, its length clipped to max_offset (a length keeps
    its direction); without it the correction is per axis, each clipped to +-max_offset."""
    excess = np.asarray(k2, float) * (np.asarray(f_measured, float) - np.asarray(f_sim, float))
    if normal is None:
        return k1 * np.asarray(p_sim, float) + np.clip(excess, -max_offset, max_offset)
    n = np.asarray(normal, float)
    offset = n * float(n @ excess)
    length = float(np.linalg.norm(offset))
    if length > max_offset:
        offset *= max_offset / length
    return k1 * np.asarray(p_sim, float) + offset


def low_pass(previous, measured, dt: float, tau: float) -> np.ndarray:
    """One step of a first-order low-pass filter with time constant tau."""
    a = dt / (tau + dt)
    return np.asarray(previous, float) + a * (np.asarray(measured, float) - np.asarray(previous, float))


@dataclass(frozen=True)
class StopReport:
    arm: str
    stopped: bool
    time: float = float("nan")       # [s] when the force limit was exceeded
    force: tuple = (np.nan,) * 3     # measured force at that moment [N]
    limit: float = float("nan")

    def message(self) -> str:
        if not self.stopped:
            return f"arm {self.arm}: no stop"
        return (f"arm {self.arm}: force limit {self.limit:.1f} N exceeded at t={self.time:.3f} s "
                f"(|f|={np.linalg.norm(self.force):.1f} N); motion stopped, arm backed off and held")


def make_hybrid_controller(scenario, arm: str, plan: ToolPlan, cfg: RobotConfig, q0, retreat: float = 0.01):
    """A Drake LeafSystem (built lazily so importing this module needs no Drake).

    Inputs: `measured_wrench` (6: force, torque on the tool, world), `arm_state` (14: q, v).
    Outputs: `desired_state` (14) for the inverse-dynamics controller, `commanded_position` (3),
    `filtered_force` (3), `stopped` (1).
    """
    from pydrake.systems.framework import BasicVector, LeafSystem
    from psag.robot.ik import DiffIK

    class HybridMotionForceController(LeafSystem):
        def __init__(self):
            super().__init__()
            self.arm, self.plan, self.cfg = arm, plan, cfg
            self.diffik = DiffIK(scenario, arm, cfg, dt=cfg.control_dt, free_axis=plan.free_axis)
            self.f_in = self.DeclareVectorInputPort("measured_wrench", 6)
            self.x_in = self.DeclareVectorInputPort("arm_state", 14)
            q0a = np.asarray(q0, float)
            p0 = self.diffik.tool_pose(q0a).translation()
            # state: q_d(7) v_d(7) f_filt(3) p_cmd(3) stopped(1) stop_time(1) stop_force(3) p_hold(3) quat_hold(4)
            x0 = np.concatenate([q0a, np.zeros(7), plan.force[0], p0, [0.0, np.nan], [np.nan] * 3, p0, plan.quat[0]])
            self.xd = self.DeclareDiscreteState(BasicVector(x0))
            # First update after one period: the weld's reaction force (the sensor) exists only
            # once the plant has taken a step; before that the arm holds q0.
            self.DeclarePeriodicDiscreteUpdateEvent(cfg.control_dt, cfg.control_dt, self._update)
            ticket = {self.xd_ticket()}
            self.DeclareVectorOutputPort("desired_state", 14, lambda c, o: o.SetFromVector(self._x(c)[0:14]), ticket)
            self.DeclareVectorOutputPort("filtered_force", 3, lambda c, o: o.SetFromVector(self._x(c)[14:17]), ticket)
            self.DeclareVectorOutputPort("commanded_position", 3, lambda c, o: o.SetFromVector(self._x(c)[17:20]), ticket)
            self.DeclareVectorOutputPort("stopped", 1, lambda c, o: o.SetFromVector(self._x(c)[20:21]), ticket)

        def _x(self, context):
            return context.get_discrete_state(self.xd).get_value()

        def _update(self, context, discrete_state):
            x = self._x(context).copy()
            t = context.get_time()
            w = self.f_in.Eval(context)
            f_meas = np.asarray(w[:3])
            q_meas = np.asarray(self.x_in.Eval(context)[:7])
            q_d = x[0:7]
            x[14:17] = low_pass(x[14:17], f_meas, self.cfg.control_dt, self.cfg.force_filter_tau)
            p_s, quat_s, f_s = self.plan.at(t)
            n_s = self.plan.normal_at(t)
            if x[20] < 0.5 and np.linalg.norm(f_meas) > self.cfg.force_limit:
                # Stop: back off along the force the material exerts, from where the tool is.
                x[20], x[21], x[22:25] = 1.0, t, f_meas
                X = self.diffik.tool_pose(q_meas)
                x[25:28] = X.translation() + retreat * f_meas / np.linalg.norm(f_meas)
                x[28:32] = X.rotation().ToQuaternion().wxyz()
                q_d = q_meas
            if x[20] > 0.5:
                p_cmd, quat, q_nom = x[25:28], x[28:32], None
            else:
                p_cmd = commanded_position(p_s, x[14:17], f_s, self.cfg.k1, self.cfg.k2, self.cfg.max_force_offset, n_s)
                quat, q_nom = quat_s, self.plan.q_at(t)
            q_next, v, _ = self.diffik.step(q_d, (p_cmd, quat), q_nominal=q_nom)
            x[0:7], x[7:14], x[17:20] = q_next, v, p_cmd
            discrete_state.set_value(self.xd, x)

        def report(self, context) -> StopReport:
            x = self._x(context)
            if x[20] < 0.5:
                return StopReport(self.arm, False, limit=self.cfg.force_limit)
            return StopReport(self.arm, True, float(x[21]), tuple(x[22:25]), self.cfg.force_limit)

    return HybridMotionForceController()
