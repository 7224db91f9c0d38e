"""The robot program: IK through Drake along key poses, checks, and the files round-trip."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from psag.transfer.errors import TransferError
from psag.transfer.program import ArmProgram, Program, plan_arm, read_program, write_program


def _X(pos, rpy_deg):
    X = np.eye(4)
    X[:3, :3] = Rotation.from_euler("xyz", rpy_deg, degrees=True).as_matrix()
    X[:3, 3] = pos
    return X


def test_program_round_trips(tmp_path):
    rng = np.random.default_rng(0)
    arms = {}
    for a, n in (("left", 4), ("right", 6)):
        t = np.arange(n) * 0.002
        X = np.stack([_X(rng.uniform(-0.5, 0.5, 3), rng.uniform(-180, 180, 3)) for _ in range(n)])
        arms[a] = ArmProgram(a, "knife" if a == "right" else None, t, rng.normal(size=(n, 7)), rng.normal(size=(n, 7)),
                             X, rng.normal(size=(n, 3)))
    header = {"robot": "two Franka Panda", "control_period_s": 0.002, "scenario": "cut_vegetable",
              "arms": {"right": {"tool": "knife"}, "left": {"tool": None}}}
    p = Program("cut_vegetable", 0.002, arms, header)
    write_program(p, tmp_path)
    back = read_program(tmp_path)
    assert back.header == header and back.control_dt == 0.002 and sorted(back.arms) == ["left", "right"]
    for a, ap in arms.items():
        b = back.arms[a]
        assert b.tool == ap.tool
        for k in ("t", "q", "qd", "force", "tool_pose"):
            np.testing.assert_allclose(getattr(b, k), getattr(ap, k), atol=1e-12, err_msg=f"{a}.{k}")


@pytest.fixture(scope="module")
def iks():
    from psag.robot.config import RobotConfig
    from psag.robot.ik import DiffIK, PoseIK
    from psag.robot.scenario import load_scenario
    sc, cfg = load_scenario("cut_vegetable"), RobotConfig(ik_restarts=3)
    return sc, PoseIK(sc, cfg), DiffIK(sc, "right", cfg)


def test_plan_arm_tracks_key_poses_within_a_millimetre(iks):
    sc, pose_ik, diff_ik = iks
    t_key = np.array([0.0, 0.1, 0.2])
    X_key = np.stack([_X([0.5, 0.0, 0.2], [180, 0, 90]), _X([0.5, 0.0, 0.17], [180, 0, 90]),
                      _X([0.52, 0.0, 0.15], [180, 0, 100])])
    ap, q_full = plan_arm(pose_ik, diff_ik, "right", t_key, X_key, np.zeros((3, 3)), 0.002,
                          pose_ik.station.default_q())
    assert len(ap.t) == 101 and ap.q.shape == (101, 7)
    assert max(r[0] for r in ap.key_residuals) < 1.0
    assert ap.track_residual_mm.max() < 1.0 and ap.track_residual_deg.max() < 0.5
    # FK of the key solution is the key pose (independent of the tracking)
    from psag.robot.ik import pose_error
    from pydrake.math import RigidTransform
    dp, da = pose_error(pose_ik.tool_pose(q_full, "right"), RigidTransform(X_key[-1]))
    assert dp < 1e-3 and da < 1.0


def test_unreachable_key_pose_is_a_clear_error(iks):
    sc, pose_ik, diff_ik = iks
    with pytest.raises(TransferError, match="key pose 1 of 2 .*unreachable"):
        plan_arm(pose_ik, diff_ik, "right", np.array([0.0, 0.1]),
                 np.stack([_X([0.5, 0.0, 0.2], [180, 0, 90]), _X([1.6, 0.0, 0.2], [180, 0, 90])]),
                 np.zeros((2, 3)), 0.002, pose_ik.station.default_q())


def test_slowed_stretches_each_segment_to_the_tool_limits():
    from psag.transfer.run import slowed
    t = np.array([0.0, 0.1, 0.2, 0.3])
    X = np.stack([_X([0, 0, 0], [0, 0, 0]), _X([0.05, 0, 0], [0, 0, 0]), _X([0.05, 0, 0], [0, 0, 9]),
                  _X([0.06, 0, 0], [0, 0, 9])])
    t2, f = slowed(t, X, 0.2, 45.0)          # 0.5 m/s, 90 deg/s, then 0.1 m/s asked: 0.25 s, 0.2 s, 0.1 s
    np.testing.assert_allclose(t2, [0.0, 0.25, 0.45, 0.55])
    assert f == pytest.approx(0.55 / 0.3)
    assert slowed(t, X, 1.0, 180.0)[1] == 1.0


def test_plan_arm_with_a_free_axis_keeps_the_axis_and_follows_the_turn_it_solved():
    # Ground truth: key poses made by forward kinematics of the carton arm's start configuration, then
    # turned about the carton's axis (tool z) by 90 and 150 deg: a known solution keeps each axis and
    # position. The program's key poses are the turn the IK took: the commanded pose at each key is the
    # forward kinematics of the tracked joints there, and its axis is the target's.
    from psag.robot.config import RobotConfig
    from psag.robot.ik import DiffIK, PoseIK
    from psag.robot.scenario import load_scenario
    sc, cfg = load_scenario("pour_liquid"), RobotConfig(ik_restarts=3)
    pose_ik, diff_ik = PoseIK(sc, cfg), DiffIK(sc, "right", cfg)
    q0 = pose_ik.station.default_q()
    X0 = pose_ik.tool_pose(q0, "right").GetAsMatrix4()
    turn = lambda deg: Rotation.from_euler("z", deg, degrees=True).as_matrix()
    X_key = np.stack([X0, X0.copy(), X0.copy()])
    X_key[1, :3, :3] = X0[:3, :3] @ turn(90)
    X_key[2, :3, :3] = X0[:3, :3] @ turn(150)
    X_key[2, :3, 3] += [0.0, 0.02, 0.02]
    from psag.transfer.run import slowed
    ap, _ = plan_arm(pose_ik, diff_ik, "right", np.array([0.0, 0.5, 1.0]), X_key, np.zeros((3, 3)), 0.002, q0,
                     free_axis=(0.0, 0.0, 1.0), retime=lambda t, X: slowed(t, X, 0.2, 45.0)[0])
    for k, tk in enumerate(ap.key_times):
        s = int(round((tk - ap.key_times[0]) / 0.002))
        np.testing.assert_allclose(ap.tool_pose[s, :3, 3], X_key[k, :3, 3], atol=1e-9)
        assert np.degrees(np.arccos(np.clip(ap.tool_pose[s, :3, 2] @ X_key[k, :3, 2], -1, 1))) <= 1.0
    assert ap.track_residual_mm.max() < 1.0 and ap.track_residual_deg.max() < 1.0
    # the retimed program keeps to the tool's limits whatever turn the IK took (45 deg/s, 0.2 m/s)
    R = ap.tool_pose[:, :3, :3]
    rate = [np.degrees(Rotation.from_matrix(R[i].T @ R[i + 1]).magnitude()) / 0.002 for i in range(len(R) - 1)]
    assert max(rate) <= 45.0 * 1.01
    assert np.linalg.norm(np.diff(ap.tool_pose[:, :3, 3], axis=0), axis=1).max() / 0.002 <= 0.2 * 1.01


def test_plan_arm_follows_a_pour_at_the_workspace_edge_where_differential_ik_alone_strays():
    # Two key poses of a ci pour (the carton 0.67 m out, tilting): differential IK from the first key's
    # joints alone ran joint 7 into its limit between them and missed the path by 1.6 mm / 3.8 deg (on
    # the whole pour by 98 mm). Expectation, independent of the planner: the tool's position, by
    # forward kinematics of the program's joints, on the straight segment between the two key
    # positions at every step (linear in time), and the carton's axis at the last step the key's axis.
    from psag.robot.config import RobotConfig
    from psag.robot.ik import DiffIK, PoseIK
    from psag.robot.scenario import load_scenario
    from psag.transfer.run import slowed
    sc, cfg = load_scenario("pour_liquid"), RobotConfig(ik_restarts=3)
    pose_ik, diff_ik = PoseIK(sc, cfg), DiffIK(sc, "right", cfg)
    X_key = np.tile(np.eye(4), (2, 1, 1))
    X_key[0, :3, :3] = Rotation.from_matrix([[-0.12441, -0.7073, -0.69588], [0.91606, 0.1876, -0.35445],
                                             [0.38125, -0.68157, 0.62459]]).as_matrix()
    X_key[1, :3, :3] = Rotation.from_matrix([[-0.29957, -0.54253, -0.7848], [0.68933, 0.44562, -0.57119],
                                             [0.65961, -0.7121, 0.24049]]).as_matrix()
    X_key[:, :3, 3] = [[0.66897, 0.01405, 0.1244], [0.65674, -0.00053, 0.16454]]
    ap, _ = plan_arm(pose_ik, diff_ik, "right", np.array([0.0, 0.614]), X_key, np.zeros((2, 3)), 0.002,
                     pose_ik.station.default_q(), free_axis=(0.0, 0.0, 1.0),
                     retime=lambda t, X: slowed(t, X, 0.2, 45.0)[0])
    u = (ap.t - ap.t[0]) / (ap.key_times[-1] - ap.key_times[0])
    expected = X_key[0, :3, 3] + u[:, None] * (X_key[1, :3, 3] - X_key[0, :3, 3])
    fk = np.array([diff_ik.tool_pose(q).GetAsMatrix4() for q in ap.q])
    assert np.linalg.norm(fk[:, :3, 3] - expected, axis=1).max() < 1e-3
    assert np.degrees(np.arccos(np.clip(fk[-1, :3, 2] @ X_key[1, :3, 2], -1, 1))) < 1.0
    assert ap.branch_changes == 0
