import numpy as np
import pytest

from psag.robot import panda
from psag.robot.config import RobotConfig
from psag.robot.ik import DiffIK, PoseIK, UnreachablePose, pose_error
from psag.robot.scenario import load_scenario


@pytest.fixture(scope="module")
def avocado_ik():
    return PoseIK(load_scenario("cut_avocado"), RobotConfig())


def test_reachable_poses_within_1mm_1deg_limits_and_clearance(avocado_ik):
    # Ground truth: poses made by forward kinematics of configurations that are themselves
    # within the limits and clear of the other arm, so a solution is known to exist.
    ik = avocado_ik
    rng = np.random.default_rng(1)
    q_base = ik.station.default_q()
    idx = [ik.plant.GetJointByName(j, ik.station.arms["right"].model).position_start() for j in panda.JOINTS]
    targets = []
    while len(targets) < 4:
        q = q_base.copy()
        q[idx] = np.clip(np.array(ik.station.arms["right"].q0) + rng.normal(scale=0.35, size=7), ik.lo, ik.hi)
        if ik.min_distance(q) > 0.03:
            targets.append(ik.tool_pose(q, "right"))
    for X in targets:
        s = ik.solve("right", X, q_base)
        dp, da = pose_error(ik.tool_pose(s.q, "right"), X)
        assert dp <= 1e-3 and da <= 1.0
        assert np.all(s.q_arm >= ik.lo) and np.all(s.q_arm <= ik.hi)
        assert s.min_distance >= ik.cfg.ik_min_distance - 1e-4
        np.testing.assert_array_equal(np.delete(s.q, idx), np.delete(q_base, idx))  # other arm untouched


def test_unreachable_pose_is_reported(avocado_ik):
    with pytest.raises(UnreachablePose, match="beyond the Panda's reach"):
        avocado_ik.solve("right", ([1.6, -0.3, 0.3], [0, 1, 0, 0]))


def test_pose_inside_the_other_arm_is_refused():
    # The left arm's holder sits at (0.5, 0.02, 0.12): putting the knife there collides.
    import dataclasses
    ik = PoseIK(load_scenario("cut_avocado"), dataclasses.replace(RobotConfig(), ik_restarts=2))
    X_holder = ik.tool_pose(ik.station.default_q(), "left")
    with pytest.raises(UnreachablePose, match="clearance between the arms"):
        ik.solve("right", (X_holder.translation(), [0, 1, 0, 0]))


def test_differential_ik_streams_to_a_target_within_limits():
    sc = load_scenario("roll_dough")
    cfg = RobotConfig()
    d = DiffIK(sc, "right", cfg)
    q = np.array(sc.arm("right").q0)
    X0 = d.tool_pose(q)
    target = (X0.translation() + [0.05, 0.03, -0.02], X0.rotation().ToQuaternion().wxyz())
    _, _, vel, _ = panda.joint_limits()
    for _ in range(400):
        q_next, v, status = d.step(q, target)
        assert status == "kSolutionFound"
        assert np.all(np.abs(v) <= vel * cfg.diff_ik_velocity_scale + 1e-9)
        q = q_next
    from psag.robot.ik import to_rigid_transform
    dp, da = pose_error(d.tool_pose(q), to_rigid_transform(target))
    assert dp < 1e-3 and da < 1.0


def test_pose_the_solver_calls_a_failure_is_taken_when_its_check_passes(monkeypatch):
    # Ground truth: a configuration's forward kinematics, moved 0.2 mm and turned 0.4 deg: the known
    # configuration is within the check's 1 mm / 1 deg. The solver is made to report failure on every
    # solve (as SNOPT did at the edge of the workspace on the ci pouring trial, 0.2 mm / 0.4 deg off
    # against its own 0.2 mm / 0.2 deg): the pose is still taken, on forward kinematics, limits and clearance.
    import dataclasses
    import pydrake.solvers as solvers
    from pydrake.math import RigidTransform, RotationMatrix
    ik = PoseIK(load_scenario("pour_liquid"), dataclasses.replace(RobotConfig(), ik_restarts=1))
    q_base = ik.station.default_q()
    idx = [ik.plant.GetJointByName(j, ik.station.arms["right"].model).position_start() for j in panda.JOINTS]
    q = q_base.copy()
    q[idx] = ik.station.arms["right"].q0
    X = ik.tool_pose(q, "right")
    target = RigidTransform(X.rotation().multiply(RotationMatrix.MakeXRotation(np.radians(0.4))),
                            X.translation() + [2e-4, 0.0, 0.0])
    real = solvers.Solve

    class Failed:
        def __init__(self, r):
            self.r = r

        def is_success(self):
            return False

        def GetSolution(self, v):
            return self.r.GetSolution(v)

    monkeypatch.setattr(solvers, "Solve", lambda *a, **k: Failed(real(*a, **k)))
    s = ik.solve("right", target, q_base)
    dp, da = pose_error(ik.tool_pose(s.q, "right"), target)
    assert dp <= 1e-3 and da <= 1.0
    assert np.all(s.q_arm >= ik.lo - 1e-6) and np.all(s.q_arm <= ik.hi + 1e-6)
    assert s.min_distance >= ik.cfg.ik_min_distance - 1e-4


def test_free_axis_turns_a_round_tool_to_reach():
    # Ground truth: a configuration of the carton arm and its forward kinematics X. The target asks for
    # X turned 180 deg about the carton's axis (tool z) at the same point: with the axis free, the known
    # configuration is a solution, so the pose is reached with the axis where the target has it.
    from pydrake.math import RigidTransform, RotationMatrix
    ik = PoseIK(load_scenario("pour_liquid"), RobotConfig(ik_restarts=4))
    q_base = ik.station.default_q()
    idx = [ik.plant.GetJointByName(j, ik.station.arms["right"].model).position_start() for j in panda.JOINTS]
    q = q_base.copy()
    q[idx] = ik.station.arms["right"].q0
    X = ik.tool_pose(q, "right")
    target = RigidTransform(X.rotation().multiply(RotationMatrix.MakeZRotation(np.pi)), X.translation())
    s = ik.solve("right", target, q_base, free_axis=(0.0, 0.0, 1.0))
    Xs = ik.tool_pose(s.q, "right")
    assert np.linalg.norm(Xs.translation() - target.translation()) <= 1e-3
    z_got, z_want = Xs.rotation().matrix()[:, 2], target.rotation().matrix()[:, 2]
    assert np.degrees(np.arccos(np.clip(z_got @ z_want, -1, 1))) <= 1.0
    assert s.angle_error_deg <= 1.0 and s.min_distance >= ik.cfg.ik_min_distance - 1e-4


def test_differential_ik_leaves_a_free_axis_turn_alone_and_draws_the_self_motion_to_a_nominal_posture():
    # Expectations from geometry alone: (1) a target turned only about the carton's axis (tool z) is
    # already met for a tool round about that axis, so the step is (nearly) zero, while without the
    # free axis the arm turns; (2) a target at the current pose with a nominal posture that differs
    # in the arm's self-motion: the joints move towards it and the tool stays where it is.
    from pydrake.math import RigidTransform, RotationMatrix
    sc, cfg = load_scenario("pour_liquid"), RobotConfig()
    q0 = np.array(sc.arm("right").q0)
    free, full = DiffIK(sc, "right", cfg, free_axis=(0.0, 0.0, 1.0)), DiffIK(sc, "right", cfg)
    X0 = free.tool_pose(q0)
    turned = RigidTransform(X0.rotation().multiply(RotationMatrix.MakeZRotation(0.01)), X0.translation())
    _, v_free, _ = free.step(q0, turned)
    _, v_full, _ = full.step(q0, turned)
    assert np.linalg.norm(v_free) < 1e-3 * np.linalg.norm(v_full)
    # the self-motion of the 7-joint arm: a joint-space direction that leaves the tool pose unchanged
    J = np.zeros((6, 7))
    for j in range(7):
        d = np.zeros(7)
        d[j] = 1e-6
        Xd = full.tool_pose(q0 + d)
        J[:3, j] = (Xd.translation() - X0.translation()) / 1e-6
        J[3:, j] = (RotationMatrix(X0.rotation().inverse().multiply(Xd.rotation())).ToAngleAxis().axis()
                    * RotationMatrix(X0.rotation().inverse().multiply(Xd.rotation())).ToAngleAxis().angle() / 1e-6)
    null = np.linalg.svd(J)[2][-1]
    q_nom = q0 + 0.2 * null
    q = q0.copy()
    for _ in range(50):
        q, _, _ = full.step(q, X0, q_nominal=q_nom)
    dp, da = pose_error(full.tool_pose(q), X0)
    assert np.linalg.norm(q - q_nom) < 0.5 * np.linalg.norm(q0 - q_nom)
    assert dp < 1e-3 and da < 0.5
