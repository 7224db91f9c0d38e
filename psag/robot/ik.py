"""Inverse kinematics with Drake.

`PoseIK` solves for the joint angles of one arm that put its tool frame at a world pose, within
the joint limits and keeping a clearance between the two arms (tools included), with restarts
from random seeds; it raises `UnreachablePose` with the best residual when no solution exists.
A tool that is round about an axis of its own frame through its origin (the pouring carton's
cylinder) may be given that axis (`free_axis`): the IK then constrains only the axis's direction
and searches the turn about it (the solution's pose says which it took). A solution is taken when
its forward kinematics passes the check (within 1 mm and 1 deg, the joint limits, the clearance),
whatever the solver's own verdict on its tighter tolerances (ik_position_tol, ik_angle_tol_deg):
near the edge of the workspace the solver may stop 0.2 mm and 0.4 deg off and call that a failure.
`DiffIK` streams Cartesian targets through Drake's differential IK (a QP with joint position and
velocity limits) on the arm's control plant.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from psag.robot import panda
from psag.robot.config import RobotConfig
from psag.robot.scenario import Scenario

PANDA_REACH = 0.855  # published maximum reach of the Panda from joint 2 [m]


class UnreachablePose(ValueError):
    """No joint configuration within limits and clearances puts the tool at the target; `best` (where
    PoseIK raises it) is the least-residual IKSolution it tried."""
    best = None


@dataclass(frozen=True)
class IKSolution:
    q: np.ndarray                 # full station position vector (both arms)
    q_arm: np.ndarray             # the solved arm's 7 joint angles
    position_error: float         # [m]
    angle_error_deg: float
    min_distance: float           # smallest signed distance among unfiltered pairs [m]


def to_rigid_transform(X):
    from pydrake.math import RigidTransform
    if isinstance(X, RigidTransform):
        return X
    if hasattr(X, "rigid_transform"):
        return X.rigid_transform()
    pos, quat = X
    from pydrake.common.eigen_geometry import Quaternion
    q = np.asarray(quat, float)
    return RigidTransform(Quaternion(q / np.linalg.norm(q)), np.asarray(pos, float))


def pose_error(X_a, X_b) -> tuple[float, float]:
    """(position error [m], rotation angle [deg]) between two RigidTransforms."""
    dp = float(np.linalg.norm(X_a.translation() - X_b.translation()))
    R = X_a.rotation().inverse().multiply(X_b.rotation())
    ang = float(np.degrees(R.ToAngleAxis().angle()))
    return dp, ang


class PoseIK:
    def __init__(self, scenario: Scenario, cfg: RobotConfig):
        from psag.robot.station import build_station
        self.cfg = cfg
        self.station = build_station(scenario, cfg)
        self.diagram = self.station.builder.Build()
        self.plant = self.station.plant
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = self.plant.GetMyContextFromRoot(self.context)
        self.lo, self.hi, _, _ = panda.joint_limits()
        self._rng = np.random.default_rng(cfg.ik_seed)

    def tool_pose(self, q: np.ndarray, arm: str):
        a = self.station.arms[arm]
        self.plant.SetPositions(self.plant_context, q)
        return self.plant.EvalBodyPoseInWorld(self.plant_context, a.tool_body)

    def min_distance(self, q: np.ndarray) -> float:
        self.plant.SetPositions(self.plant_context, q)
        qo = self.plant.get_geometry_query_input_port().Eval(self.plant_context)
        pairs = qo.ComputeSignedDistancePairwiseClosestPoints(max_distance=1.0)
        return min([p.distance for p in pairs], default=np.inf)

    def solve(self, arm: str, X_WT, q_current: np.ndarray | None = None, free_axis=None,
              restarts: bool = True) -> IKSolution:
        """Joint angles of `arm` that put its tool frame at X_WT; the other arm stays at q_current.
        free_axis (tool frame): only that axis's direction is constrained (the turn about it is free)
        and the solution's angle error is that axis's. restarts=False: from q_current's own joints
        only (a continuation along a path: the solution stays on q_current's branch, or none)."""
        from pydrake.multibody.inverse_kinematics import InverseKinematics
        from pydrake.solvers import Solve

        if arm not in self.station.arms or self.station.arms[arm].tool_body is None:
            raise ValueError(f"IK: arm {arm!r} holds no tool (arms: {list(self.station.arms)})")
        X_WT = to_rigid_transform(X_WT)
        a = self.station.arms[arm]
        plant = self.plant
        q_current = self.station.default_q() if q_current is None else np.asarray(q_current, float)
        idx = _arm_position_indices(plant, a.model)
        tool_frame = a.tool_body.body_frame()
        tol_p, tol_a = self.cfg.ik_position_tol, np.radians(self.cfg.ik_angle_tol_deg)
        axis = None if free_axis is None else np.asarray(free_axis, float) / np.linalg.norm(free_axis)

        seeds = [q_current[idx]]
        if restarts:
            seeds += [panda.HOME_Q, np.array(a.q0)]
            seeds += [self._rng.uniform(self.lo, self.hi) for _ in range(self.cfg.ik_restarts)]
        best = None
        for seed in seeds:
            ik = InverseKinematics(plant, self.plant_context, with_joint_limits=True)
            prog, qv = ik.get_mutable_prog(), ik.q()
            others = [i for i in range(plant.num_positions()) if i not in set(idx)]
            if others:
                prog.AddBoundingBoxConstraint(q_current[others], q_current[others], qv[others])
            ik.AddPositionConstraint(tool_frame, np.zeros(3), plant.world_frame(),
                                     X_WT.translation() - tol_p / np.sqrt(3), X_WT.translation() + tol_p / np.sqrt(3))
            if axis is None:
                ik.AddOrientationConstraint(plant.world_frame(), X_WT.rotation(), tool_frame,
                                            _identity_rotation(), tol_a)
            else:
                ik.AddAngleBetweenVectorsConstraint(plant.world_frame(), X_WT.rotation().matrix() @ axis,
                                                    tool_frame, axis, 0.0, tol_a)
            ik.AddMinimumDistanceLowerBoundConstraint(self.cfg.ik_min_distance, 0.05)
            q_guess = q_current.copy()
            q_guess[idx] = seed
            prog.AddQuadraticErrorCost(np.eye(len(idx)) * 1e-2, q_current[idx], qv[idx])
            result = Solve(prog, q_guess)
            q = result.GetSolution(qv)
            sol = self._check(arm, X_WT, q, idx, axis)
            if best is None or _score(sol) < _score(best):
                best = sol
            if self._acceptable(sol):      # the check's own verdict, not the solver's (see the module doc)
                return sol
        exc = UnreachablePose(self._explain(arm, X_WT, best))
        exc.best = best                    # the least-residual solution tried (IKSolution)
        raise exc

    def _check(self, arm, X_WT, q, idx, axis=None) -> IKSolution:
        X = self.tool_pose(q, arm)
        dp, da = pose_error(X, X_WT)
        if axis is not None:
            da = axis_error_deg(X, X_WT, axis)
        return IKSolution(q, q[idx], dp, da, self.min_distance(q))

    def _acceptable(self, s: IKSolution) -> bool:
        return (s.position_error <= 1e-3 and s.angle_error_deg <= 1.0
                and s.min_distance >= self.cfg.ik_min_distance - 1e-4
                and np.all(s.q_arm >= self.lo - 1e-6) and np.all(s.q_arm <= self.hi + 1e-6))

    def _explain(self, arm: str, X_WT, s: IKSolution) -> str:
        a = self.station.arms[arm]
        X_WB = self.plant.GetFrameByName("panda_link0", a.model).CalcPoseInWorld(self.plant_context)
        shoulder = X_WB.translation() + X_WB.rotation().matrix() @ np.array([0, 0, 0.333])
        reach = float(np.linalg.norm(X_WT.translation() - shoulder))
        why = []
        if reach > PANDA_REACH:
            why.append(f"target is {reach:.3f} m from the shoulder, beyond the Panda's reach of {PANDA_REACH} m")
        if s.min_distance < self.cfg.ik_min_distance - 1e-4:
            why.append(f"best solution violates the {self.cfg.ik_min_distance} m clearance (distance {s.min_distance:.4f} m)")
        why = "; ".join(why) or (f"no configuration within the joint limits that keeps the {self.cfg.ik_min_distance} m "
                                 "clearance between the arms (tools included) reaches it")
        p = np.round(X_WT.translation(), 4).tolist()
        return (f"arm {arm!r}: tool pose at {p} is unreachable: {why} "
                f"(best residual {s.position_error * 1e3:.1f} mm, {s.angle_error_deg:.1f} deg)")


def axis_error_deg(X_a, X_b, axis) -> float:
    """Angle [deg] between the tool-frame `axis` of two RigidTransforms (the turn about it ignored)."""
    a = X_a.rotation().matrix() @ axis
    b = X_b.rotation().matrix() @ axis
    return float(np.degrees(np.arccos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0))))


def free_axis_flag(axis) -> np.ndarray:
    """Drake's end-effector velocity flag (angular x, y, z, then linear, tool frame) that leaves the turn
    about `axis`, a coordinate axis of the tool frame, untracked."""
    a = np.abs(np.asarray(axis, float)) / np.linalg.norm(axis)
    k = int(np.argmax(a))
    if a[k] < 1.0 - 1e-9:
        raise ValueError(f"DiffIK: free_axis must be a coordinate axis of the tool frame, got {list(axis)}")
    flag = np.ones(6, bool)
    flag[k] = False
    return flag


def _score(s: IKSolution) -> float:
    return s.position_error / 1e-3 + s.angle_error_deg + 10 * max(0.0, -s.min_distance)


def _identity_rotation():
    from pydrake.math import RotationMatrix
    return RotationMatrix()


def _arm_position_indices(plant, model) -> list[int]:
    return [plant.GetJointByName(j, model).position_start() for j in panda.JOINTS]


class DiffIK:
    """Streaming Cartesian targets -> joint positions for one arm (Drake differential IK).

    free_axis (a coordinate axis of the tool frame): the tool is round about it, its turn about that
    axis is not tracked (Drake's end-effector velocity flag). `step(..., q_nominal=)` regulates the
    arm's self-motion (the null space of the tracked task) towards q_nominal, at
    robot.diff_ik_centering_gain: a planned joint path keeps the arm on the plan's branch, where
    the least-norm step alone drifts along the self-motion into a joint limit and stalls there."""

    def __init__(self, scenario: Scenario, arm: str, cfg: RobotConfig, dt: float | None = None, free_axis=None):
        from pydrake.multibody.inverse_kinematics import DifferentialInverseKinematicsParameters
        from psag.robot.station import arm_control_plant
        self.plant, self.model, self.tool_body = arm_control_plant(scenario, arm, cfg)
        if self.tool_body is None:
            raise ValueError(f"DiffIK: arm {arm!r} holds no tool")
        self.context = self.plant.CreateDefaultContext()
        self.dt = dt or cfg.control_dt
        lo, hi, vel, _ = panda.joint_limits()
        p = DifferentialInverseKinematicsParameters(7, 7)
        p.set_time_step(self.dt)
        p.set_joint_position_limits((lo, hi))
        v = vel * cfg.diff_ik_velocity_scale
        p.set_joint_velocity_limits((-v, v))
        p.set_nominal_joint_position(np.array(panda.HOME_Q))
        p.set_joint_centering_gain(np.eye(7) * 0.0)
        if free_axis is not None:
            p.set_end_effector_velocity_flag(free_axis_flag(free_axis))
        self.free_axis = None if free_axis is None else np.asarray(free_axis, float)
        self.centering = np.eye(7) * cfg.diff_ik_centering_gain
        self.params = p

    def tool_pose(self, q: np.ndarray):
        self.plant.SetPositions(self.context, q)
        return self.plant.EvalBodyPoseInWorld(self.context, self.tool_body)

    def step(self, q: np.ndarray, X_WT_desired, q_nominal=None) -> tuple[np.ndarray, np.ndarray, str]:
        """One step toward the target: (q_next, v, status name); q_nominal: the posture the arm's
        self-motion is drawn to (none: no regulation)."""
        from pydrake.multibody.inverse_kinematics import (DoDifferentialInverseKinematics,
                                                          DifferentialInverseKinematicsStatus)
        if q_nominal is None:
            self.params.set_joint_centering_gain(np.zeros((7, 7)))
        else:
            self.params.set_nominal_joint_position(np.asarray(q_nominal, float))
            self.params.set_joint_centering_gain(self.centering)
        self.plant.SetPositions(self.context, q)
        self.plant.SetVelocities(self.context, np.zeros(7))
        res = DoDifferentialInverseKinematics(self.plant, self.context, to_rigid_transform(X_WT_desired),
                                              self.tool_body.body_frame(), self.params)
        if res.status != DifferentialInverseKinematicsStatus.kSolutionFound or res.joint_velocities is None:
            return q.copy(), np.zeros(7), str(res.status).split(".")[-1]
        v = np.asarray(res.joint_velocities).ravel()
        return q + v * self.dt, v, "kSolutionFound"
