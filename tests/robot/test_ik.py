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
