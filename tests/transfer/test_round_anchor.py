"""A round anchor (a cup) has no heading: the transfer turns it to start the tool nearest the robot's
start; and the robot's tool is kept above the table where the demonstration's smaller tool was not."""
import numpy as np
from scipy.spatial.transform import Rotation

from psag.transfer.nunocs import CanonicalFrame, carry
from psag.transfer.run import TABLE_CLEARANCE_M, above_table, heading_nearest, round_about_up, turned_about_up


def _cylinder(r=0.04, h=0.1, n=2000, seed=0):
    rng = np.random.default_rng(seed)
    a, z = rng.uniform(0, 2 * np.pi, n), rng.uniform(-h / 2, h / 2, n)
    return np.c_[r * np.cos(a), r * np.sin(a), z]


def test_round_about_up_tells_a_cylinder_from_a_box():
    rng = np.random.default_rng(1)
    box = rng.uniform(-1, 1, (2000, 3)) * [0.04, 0.04, 0.05]
    assert round_about_up(_cylinder())
    assert round_about_up(_cylinder() * [1.0, 1.4, 1.0])      # scaled per axis by a fit: still round, normalised
    assert not round_about_up(box)
    assert not round_about_up(_cylinder()[:, [2, 1, 0]])      # round about x, not about its up axis z


def test_turned_about_up_keeps_the_com_and_turns_the_axes():
    T = np.eye(4)
    T[:3, 3] = [0.5, 0.1, 0.0]
    F = CanonicalFrame(T, np.array([0.01, 0.0, 0.05]), np.array([0.08, 0.08, 0.1]))
    G = turned_about_up(F, 90.0)
    com = lambda F: F.world_from_object[:3, :3] @ F.com + F.world_from_object[:3, 3]
    np.testing.assert_allclose(com(G), com(F), atol=1e-12)
    np.testing.assert_allclose(G.world_from_object[:3, 0], [0, 1, 0], atol=1e-12)


def test_heading_nearest_brings_the_carried_start_to_the_robot_side():
    # demo cup at the origin, the tool 0.1 m from its axis on -x; test cup at (0.5, 0) with its fitted
    # frame turned 90 deg; the robot's start at (0.4, -0.1): the carried start lands on the circle of
    # radius 0.1 about the test cup's axis, nearest the start (analytic: along the start's direction)
    ext = np.array([0.08, 0.08, 0.1])
    demo = CanonicalFrame(np.eye(4), np.zeros(3), ext)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    T[:3, 3] = [0.5, 0.0, 0.0]
    test = CanonicalFrame(T, np.zeros(3), ext)
    p_demo, start = np.array([-0.1, 0.0, 0.1]), np.array([0.4, -0.1, 0.1])
    F = heading_nearest(demo, test, p_demo, start)
    got = carry(demo, F, p_demo[None])[0]
    d = (start - [0.5, 0.0, 0.1]) / np.linalg.norm(start - [0.5, 0.0, 0.1])
    np.testing.assert_allclose(got, [0.5, 0.0, 0.1] + 0.1 * d, atol=0.1 * np.radians(2.6))


def test_above_table_lifts_the_robot_carton_out_of_the_table_only():
    from psag.robot.geometry import lowest_z
    from psag.robot.scenario import load_scenario
    shapes = load_scenario("pour_liquid").tool("carton").shapes        # a cup, radius 0.035, half height 0.09
    up = np.eye(4)
    up[:3, 3] = [0.5, 0.0, 0.05]                                        # upright: its bottom at -0.04
    side = np.eye(4)
    side[:3, :3] = Rotation.from_euler("x", 90, degrees=True).as_matrix()
    side[:3, 3] = [0.5, 0.0, 0.1]                                       # on its side: its lowest rim at 0.065
    X, lift = above_table(np.stack([up, side]), shapes)
    np.testing.assert_allclose(lift, [0.04 + TABLE_CLEARANCE_M, 0.0], atol=1e-9)
    assert abs(lowest_z(shapes, X[0]) - TABLE_CLEARANCE_M) < 1e-9
    np.testing.assert_allclose(X[1], side)


def test_lip_leading_puts_the_lip_on_the_side_the_pour_tilts_to():
    # A pour tilting the carton's axis 120 deg about world y: its top leans to +x, so the lip (category
    # +x, the rim it pours over) must face +x. A path whose x was flipped (the fit's sign ambiguity) is
    # turned 180 deg about the axis; the correct one is left as it is; the axis is kept either way.
    from psag.transfer.run import lip_leading
    X = np.tile(np.eye(4), (4, 1, 1))
    for k, a in enumerate((0, 40, 80, 120)):
        X[k, :3, :3] = Rotation.from_euler("y", a, degrees=True).as_matrix()
    flipped = X @ np.diag([-1.0, -1.0, 1.0, 1.0])
    np.testing.assert_allclose(lip_leading(X, (0, 0, 1)), X)
    out = lip_leading(flipped, (0, 0, 1))
    np.testing.assert_allclose(out, X, atol=1e-12)
    np.testing.assert_allclose(out[:, :3, 2], flipped[:, :3, 2])
