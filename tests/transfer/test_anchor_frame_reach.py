"""Of an anchor's frames that perception cannot tell apart (a deformable's principal axes have no signs),
the transfer takes one whose retargeted path the robot reaches: the demonstration's world and the cell
share only their up axis, so the frame closest to the demonstration's says nothing of which side of the
object the tool starts on. The ci avocado trial: the closest put the knife on the holder's side, its first
key pose 121 mm and 11 deg out of reach."""
import numpy as np

from psag.geometry import pose_matrix, quat_euler_deg
from psag.robot.ik import PANDA_REACH
from psag.robot.scenario import load_scenario
from psag.transfer.config import SCENARIOS, TransferConfig
from psag.transfer.nunocs import CanonicalFrame, retarget_poses
from psag.transfer.run import keys_reached, plan_program, reached_frame, robot_reach, robot_tool, anchor_frames
from psag.transfer.scene_model import FittedObject

TASK = "cutting_vegetable"          # the knife on the right arm, the left arm parked
EXT = np.array([0.08, 0.06, 0.05])


def _ellipsoid(n=800, seed=0):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3))
    tips = np.vstack([np.eye(3), -np.eye(3)])          # its box is exactly EXT
    return np.vstack([v / np.linalg.norm(v, axis=1, keepdims=True), tips]) * EXT / 2


def _setup(offset_x: float):
    """A deformable anchor in the cell at (0.55, -0.1), its principal axes along the cell's; the demo's
    anchor at its own origin, the tool (the robot's start orientation) lowered from `offset_x` beside it."""
    cfg = TransferConfig()
    scenario = load_scenario(SCENARIOS[TASK])
    arm, tool = robot_tool(scenario, cfg)
    start = scenario.arm(arm).start
    m = cfg.tools[tool]
    R_cat = pose_matrix(start.pos, start.quat)[:3, :3] @ pose_matrix(m.pos, quat_euler_deg(m.rpy_deg))[:3, :3].T
    T = np.eye(4)
    T[:3, 3] = [0.55, -0.1, 0.025]
    pts = _ellipsoid()
    anchor = FittedObject("tomato_1", "tomato", True, 0.9, pts @ T[:3, :3].T + T[:3, 3], T, pts)
    Td = np.eye(4)
    Td[:3, 3] = [0.0, 0.0, 0.025]
    demo = CanonicalFrame(Td, np.zeros(3), EXT)
    X = np.tile(np.eye(4), (3, 1, 1))
    X[:, :3, :3] = R_cat
    X[:, :3, 3] = [[offset_x, 0.0, 0.125], [offset_x, 0.0, 0.105], [offset_x, 0.0, 0.085]]
    mapped = lambda F: retarget_poses(X, [demo] * len(X), F)
    return cfg, anchor, demo, mapped, tool


def _shoulder_distance(p):
    return float(np.linalg.norm(np.asarray(p) - [0.0, -0.3, 0.333]))     # the right arm's joint 2


def test_a_deformable_anchor_takes_the_frame_whose_path_the_robot_reaches():
    cfg, anchor, demo, mapped, tool = _setup(0.35)
    frames = anchor_frames(anchor, demo)
    assert len(frames) >= 2
    # the frame closest to the demonstration's (its axes, the cell's) carries the tool 0.35 m beyond the
    # object, to x = 0.9: past the Panda's reach from its shoulder; its 180 deg twin to x = 0.2
    first = mapped(frames[0])
    assert abs(first[0, 0, 3] - 0.9) < 1e-6 and _shoulder_distance(first[0, :3, 3]) > PANDA_REACH + 0.05
    assert keys_reached(cfg, TASK, first, tool)[0] == 0
    F = reached_frame(frames, mapped, robot_reach(cfg, TASK), tool)
    X = mapped(F)
    np.testing.assert_allclose(X[:, 0, 3], 0.2, atol=1e-6)
    np.testing.assert_allclose(X[:, 1, 3], -0.1, atol=1e-6)
    np.testing.assert_allclose(F.world_from_object[:3, 3], anchor.T[:3, 3], atol=1e-9)   # the same CoM
    pp = plan_program(cfg, TASK, X, np.array([0.0, 0.5, 1.0]), np.zeros((3, 3)), False, tool)
    assert pp.facts["ik_success_rate"] == 1.0 and pp.facts["worst_key_residual_mm"] <= 1.0


def test_a_frame_whose_path_is_reached_whole_stays_the_demonstrations_closest():
    cfg, anchor, demo, mapped, tool = _setup(-0.2)          # the tool 0.2 m on the robot's side: x = 0.35
    frames = anchor_frames(anchor, demo)
    calls = []

    def reach(X, label, held_at):
        calls.append(X[0, 0, 3])
        return robot_reach(cfg, TASK)(X, label, held_at)

    F = reached_frame(frames, mapped, reach, tool)
    assert F is frames[0] and len(calls) == 1
    np.testing.assert_allclose(mapped(F)[0, 0, 3], 0.35, atol=1e-6)
