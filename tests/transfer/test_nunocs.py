"""NUNOCS carries points and poses between differently sized objects exactly."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from psag.transfer.nunocs import CanonicalFrame, carry, retarget_poses


def _pose(rotvec, t):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = t
    return T


def test_a_known_point_maps_between_two_boxes_of_different_size():
    # box A: 0.3 x 0.2 x 0.02 with its frame at the top-face centre (a cutting board's frame)
    A = CanonicalFrame.of_box(_pose([0, 0, 0.3], [0.1, -0.2, 0.02]), [-0.15, -0.1, -0.02], [0.15, 0.1, 0.0])
    B = CanonicalFrame.of_box(_pose([0.1, -0.2, 1.2], [0.5, 0.1, 0.03]), [-0.2, -0.06, -0.015], [0.2, 0.06, 0.0])
    # the point 5 cm above A's top face, a quarter along its length and at its far side edge
    local_A = np.array([-0.15 + 0.25 * 0.3, 0.1, 0.05])
    pA = local_A @ A.world_from_object[:3, :3].T + A.world_from_object[:3, 3]
    n = A.to_nunocs(pA)
    # expected by hand: the same fractions of B's box, and 5 cm scaled by B's thickness / A's (0.015 / 0.02)
    local_B = np.array([-0.2 + 0.25 * 0.4, 0.06, 0.05 * 0.015 / 0.02])
    expected = local_B @ B.world_from_object[:3, :3].T + B.world_from_object[:3, 3]
    np.testing.assert_allclose(B.from_nunocs(n)[0], expected, atol=1e-12)
    np.testing.assert_allclose(n[0], [0.25 - 0.5, 0.5, 0.05 / 0.02 + 0.5], atol=1e-12)
    # the box's corners map onto the corners
    np.testing.assert_allclose(B.from_nunocs(A.to_nunocs(A.from_nunocs(np.array([[0.5, 0.5, 0.5]])))),
                               B.from_nunocs(np.array([[0.5, 0.5, 0.5]])), atol=1e-12)


def test_retargeted_pose_keeps_orientation_relative_to_the_object():
    A = CanonicalFrame.of_box(_pose([0, 0, 0.0], [0, 0, 0]), [-0.1, -0.1, -0.1], [0.1, 0.1, 0.1])
    B = CanonicalFrame.of_box(_pose([0, 0, np.pi / 2], [1, 0, 0]), [-0.2, -0.1, -0.1], [0.2, 0.1, 0.1])
    tool = _pose([np.pi, 0, 0], [0.1, 0.0, 0.2])      # edge down, above A's +x face
    out = retarget_poses(tool[None], [A], B)[0]
    np.testing.assert_allclose(out[:3, 3], [1.0, 0.2, 0.2], atol=1e-12)   # B's +x (world +y) face, 0.2 m long
    np.testing.assert_allclose(out[:3, :3], B.world_from_object[:3, :3] @ tool[:3, :3], atol=1e-12)


def test_bad_frames_are_refused():
    with pytest.raises(ValueError, match="extents"):
        CanonicalFrame(np.eye(4), np.zeros(3), np.array([0.1, 0.0, 0.1]))
    with pytest.raises(ValueError, match="2 tool poses"):
        retarget_poses(np.tile(np.eye(4), (2, 1, 1)), [CanonicalFrame(np.eye(4), np.zeros(3), np.ones(3))],
                       CanonicalFrame(np.eye(4), np.zeros(3), np.ones(3)))


def test_test_frame_picks_the_symmetric_flip_closest_to_the_demonstration():
    from psag.transfer.run import test_frame
    from psag.transfer.scene_model import FittedObject

    rng = np.random.default_rng(1)
    box = rng.uniform([-0.15, -0.1, -0.02], [0.15, 0.1, 0.0], (3000, 3))
    k = rng.integers(0, 3, 3000)
    faces = np.array([[-0.15, -0.1, -0.02], [0.15, 0.1, 0.0]])
    side = rng.integers(0, 2, 3000)
    box[np.arange(3000), k] = faces[side, k]                  # points on the box's faces
    obj = FittedObject("board_1", "board", False, 1.0, box, _pose([0, 0, 0.1], [0.5, 0, 0.015]), box)
    demo = CanonicalFrame.of_box(_pose([0, 0, np.pi], [0, 0, 0]), [-0.2, -0.1, 0.0], [0.2, 0.1, 0.02])  # x, y turned
    f = test_frame(obj, demo)
    R = f.world_from_object[:3, :3]
    assert R[:, 0] @ [1, 0, 0] < -0.99 and R[:, 2] @ [0, 0, 1] > 0.99   # turned like the demonstration's, upright
    np.testing.assert_allclose(f.extents, [0.3, 0.2, 0.02], atol=1e-9)
    # a frame upside down is stood upright: z up, whatever the demonstration's fit said
    upside_down = CanonicalFrame.of_box(_pose([np.pi, 0, 0], [0, 0, 0]), [-0.2, -0.1, 0.0], [0.2, 0.1, 0.02])
    assert test_frame(obj, upside_down).world_from_object[2, 2] > 0.99
    # the flipped frame still describes the same box: its corners are the box's corners
    corners = f.from_nunocs(np.array([[0.5, 0.5, 0.5], [-0.5, -0.5, -0.5]]))
    local = (corners - obj.T[:3, 3]) @ obj.T[:3, :3]
    np.testing.assert_allclose(np.sort(local, axis=0), [[-0.15, -0.1, -0.02], [0.15, 0.1, 0.0]], atol=1e-9)
    # an L-shaped body (a quadrant of the box missing) has no flip symmetry: it keeps its fitted frame
    wedge = box[~((box[:, 0] > 0) & (box[:, 1] > 0))]
    obj2 = FittedObject("knife_1", "knife", False, 1.0, wedge, np.eye(4), wedge)
    f2 = test_frame(obj2, demo)
    np.testing.assert_allclose(f2.world_from_object[:3, :3], np.eye(3), atol=1e-12)


def test_consistent_flips_remove_sign_jumps_along_a_path():
    from psag.transfer.run import consistent_flips

    R0 = Rotation.from_euler("z", 10, degrees=True).as_matrix()
    turn = [Rotation.from_euler("z", 10 + 5 * k, degrees=True).as_matrix() for k in range(6)]
    X = np.tile(np.eye(4), (6, 1, 1))
    for k, R in enumerate(turn):
        X[k, :3, :3] = R @ (np.diag([1.0, -1.0, -1.0]) if k in (2, 4) else np.eye(3))   # the fit flipped two frames
        X[k, :3, 3] = [k * 0.01, 0, 0]
    out = consistent_flips(X, R0)
    for k, R in enumerate(turn):
        np.testing.assert_allclose(out[k, :3, :3], R, atol=1e-12)
        np.testing.assert_allclose(out[k, :3, 3], X[k, :3, 3])


def test_without_spin_keeps_the_axis_and_drops_the_turning_about_it():
    from psag.transfer.run import without_spin

    # a roller along y rolls (turns about its own axis) while its axis yaws by 20 degrees
    X = np.tile(np.eye(4), (5, 1, 1))
    for k in range(5):
        yaw = Rotation.from_euler("z", 5 * k, degrees=True)
        X[k, :3, :3] = (yaw * Rotation.from_euler("y", 40 * k, degrees=True)).as_matrix()
    out = without_spin(X, (0, 1, 0), np.eye(3))
    for k in range(5):
        np.testing.assert_allclose(out[k, :3, :3] @ [0, 1, 0], X[k, :3, :3] @ [0, 1, 0], atol=1e-12)
        np.testing.assert_allclose(out[k, :3, :3], Rotation.from_euler("z", 5 * k, degrees=True).as_matrix(), atol=1e-9)


def test_carry_is_nunocs_inside_the_box_and_metric_beyond_its_faces():
    from psag.transfer.nunocs import carry

    # a board 4 cm thick in the video, 2 cm in the cell, 0.4 x 0.3 m -> 0.3 x 0.2 m, turned and moved
    A = CanonicalFrame.of_box(_pose([0, 0, 0.4], [0.1, 0.2, 0.02]), [-0.2, -0.15, -0.02], [0.2, 0.15, 0.02])
    B = CanonicalFrame.of_box(_pose([0, 0, -1.0], [0.5, 0.0, 0.01]), [-0.15, -0.1, -0.01], [0.15, 0.1, 0.01])

    def world(F, local):
        T = F.world_from_object
        return np.asarray(local, float) @ T[:3, :3].T + T[:3, 3]

    # 5 cm above the top face, a quarter of the way along: the same fraction along, 5 cm above B's top (not 2.5)
    p = world(A, [0.1, 0.0, 0.07])
    np.testing.assert_allclose(carry(A, B, p[None])[0], world(B, [0.075, 0.0, 0.06]), atol=1e-12)
    # inside the box it is NUNOCS
    q = world(A, [-0.05, 0.06, -0.01])
    np.testing.assert_allclose(carry(A, B, q[None])[0], B.from_nunocs(A.to_nunocs(q))[0], atol=1e-12)
    # 1 cm beyond the far side and 3 cm under the bottom: metric offsets from those faces
    r = world(A, [0.21, -0.1, -0.05])
    np.testing.assert_allclose(carry(A, B, r[None])[0], world(B, [0.16, -0.1 * 0.1 / 0.15, -0.04]), atol=1e-12)
    # continuous at a face: just inside and just outside map within the step's size
    a, b = world(A, [0.0, 0.0, 0.02 - 1e-9]), world(A, [0.0, 0.0, 0.02 + 1e-9])
    assert np.linalg.norm(carry(A, B, a[None]) - carry(A, B, b[None])) < 1e-8
    # retarget_poses carries a tool's position the same way
    tool = np.eye(4)
    tool[:3, 3] = p
    np.testing.assert_allclose(retarget_poses(tool[None], [A], B)[0][:3, 3], world(B, [0.075, 0.0, 0.06]), atol=1e-12)


def test_level_stands_a_frame_upright_keeping_its_box_and_com():
    # an upright cup (0.08 wide, 0.12 tall) fitted lying on its side: its frame's x points up, z sideways
    R = Rotation.from_euler("y", -90, degrees=True).as_matrix()       # x -> world up
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, [0.5, 0.1, 0.06]
    F = CanonicalFrame(T, np.array([0.01, 0.0, 0.0]), np.array([0.12, 0.08, 0.08]))
    L = F.level()
    np.testing.assert_allclose(L.world_from_object[:3, 2], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(L.extents, [0.08, 0.08, 0.12], atol=1e-12)          # its height is along z now
    com = lambda G: G.world_from_object[:3, :3] @ G.com + G.world_from_object[:3, 3]
    np.testing.assert_allclose(com(L), com(F), atol=1e-12)
    # the same box in the world: its corners are the fitted box's corners
    c = lambda G: np.sort(G.from_nunocs(np.array([[s, t, u] for s in (-.5, .5) for t in (-.5, .5) for u in (-.5, .5)])), 0)
    np.testing.assert_allclose(c(L), c(F), atol=1e-12)
    # a tool 5 cm over the cup's top, carried from the cup fitted on its side to the same cup fitted upright,
    # stays 5 cm over the top (without levelling, the two fits would put it 5 cm beside the cup)
    up = CanonicalFrame(np.r_[np.c_[np.eye(3), [0.5, 0.1, 0.06]], [[0, 0, 0, 1]]], np.zeros(3), np.array([0.08, 0.08, 0.12]))
    p = np.array([[0.5, 0.1, 0.06 + 0.06 + 0.05]])
    # (F's CoM sits 1 cm higher: its top at 0.07 + 0.06)
    np.testing.assert_allclose(carry(up.level(), F.level(), p)[0], [0.5, 0.1, 0.13 + 0.05], atol=1e-12)
    # a frame tilted by a few degrees is untilted about its CoM; one already z-up is left as it is
    tilt = np.eye(4)
    tilt[:3, :3] = Rotation.from_euler("x", 9, degrees=True).as_matrix()
    np.testing.assert_allclose(CanonicalFrame(tilt, np.zeros(3), np.ones(3)).level().world_from_object, np.eye(4), atol=1e-12)
    yaw = _pose([0, 0, 0.7], [0.1, 0.2, 0.0])
    np.testing.assert_allclose(CanonicalFrame(yaw, np.zeros(3), np.ones(3)).level().world_from_object, yaw, atol=1e-12)


def test_an_unmatched_node_over_a_thinner_board_keeps_its_height():
    """The dough on a board 4 cm thick in the video, carried onto a board 2 cm thick and 1.5 times as long:
    the dough's footprint stretches with the board (it lies within the board's footprint) and its height,
    over the board's top, stays (the carry keeps distances beyond the board's faces metric)."""
    from psag.transfer.transferred import AnchorMap, transfer_nodes

    A = CanonicalFrame.of_box(np.eye(4), [-0.2, -0.15, -0.04], [0.2, 0.15, 0.0])
    B = CanonicalFrame.of_box(_pose([0, 0, 0], [0.5, 0.0, 0.015]), [-0.3, -0.15, -0.02], [0.3, 0.15, 0.0])
    row = {"frame": 0, "node": "dough", "receptacle": None, "pos_world": [0.0, 0.0, 0.02],
           "quat_world": [1.0, 0.0, 0.0, 0.0], "scale": [0.09, 0.09, 0.04]}
    out = transfer_nodes([row], "board", B.world_from_object, AnchorMap(A, B), {})[0]
    np.testing.assert_allclose(out["scale"], [0.09 * 1.5, 0.09, 0.04], atol=1e-12)
    np.testing.assert_allclose(out["pos_world"], [0.5, 0.0, 0.015 + 0.02], atol=1e-12)
