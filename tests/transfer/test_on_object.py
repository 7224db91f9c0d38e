"""The tool's contact with the object it acts on lands on the test object's corresponding region: the
receptacle's map alone puts the knife where the demonstration's vegetable lay on its board, beside a test
vegetable lying elsewhere on its own board (the ci cutting_vegetable trial: the knife 2-5 cm beside it)."""
import numpy as np
from scipy.spatial.transform import Rotation

from psag.transfer.nunocs import CanonicalFrame, contact_weight, retarget_poses
from psag.transfer.retarget import DemoTrajectory, acted_on
from psag.transfer.run import mapped_on_object
from psag.transfer.scene_model import FittedObject, SceneModel

DEMO_BOARD = np.array([0.30, 0.20, 0.018])
DEMO_VEG = np.array([0.15, 0.04, 0.03])
TEST_BOARD = np.array([0.33, 0.22, 0.02])
TEST_VEG = np.array([0.12, 0.036, 0.036])
YAW = np.radians(30)


def _T(yaw, t):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", yaw).as_matrix()
    T[:3, 3] = t
    return T


def _ellipsoid(ext, n=600, seed=0):
    v = np.random.default_rng(seed).normal(size=(n, 3))
    tips = np.vstack([np.eye(3), -np.eye(3)])          # its box is exactly ext
    return np.vstack([v / np.linalg.norm(v, axis=1, keepdims=True), tips]) * np.asarray(ext) / 2


def _box(ext):
    import itertools
    return np.array(list(itertools.product(*[(-e / 2, e / 2) for e in ext])))


# the demonstration: the board's centre at the world origin, the vegetable 5 cm along it and 2 cm across
DEMO_BOARD_F = CanonicalFrame(_T(0, [0, 0, 0.009]), np.zeros(3), DEMO_BOARD)
DEMO_VEG_F = CanonicalFrame(_T(0, [0.05, 0.02, 0.033]), np.zeros(3), DEMO_VEG)
# the knife cuts a fifth of the vegetable's length from its centre (+x), straight across it; its origin 4 cm
# above the blade's contact
CUT = np.array([0.05 + 0.2 * DEMO_VEG[0], 0.02, 0.03])
ABOVE = np.array([0.0, 0.0, 0.04])
TIMES = np.arange(9) * 0.25
CONTACT = np.array([0, 0, 0, 1, 1, 1, 0, 0, 0], bool)


def _demo(contact=CONTACT):
    P = np.array([[0.12, -0.06, 0.16], [0.10, 0.0, 0.12], [CUT[0], CUT[1], 0.08],
                  CUT + ABOVE, CUT + ABOVE - [0, 0, 0.01], CUT + ABOVE - [0, 0, 0.02],
                  [CUT[0], CUT[1], 0.09], [0.10, 0.0, 0.12], [0.12, -0.06, 0.16]])
    X = np.tile(np.eye(4), (len(P), 1, 1))
    X[:, :3, :3] = Rotation.from_euler("z", np.pi / 2).as_matrix()
    X[:, :3, 3] = P
    where = np.where(contact[:, None], CUT - [0, 0, 0.01] * (np.cumsum(contact) - 1).clip(0)[:, None], np.nan)
    return DemoTrajectory("v", "knife", "knife", "board", "board", "receptacle", TIMES, X, np.zeros((9, 3)), False,
                          DEMO_BOARD_F, "cucumber", "cucumber", DEMO_VEG_F, frozenset({"cucumber"}), contact, where)


def _scene(veg_on_board=(-0.04, -0.03)):
    """The test cell: the board at (0.5, -0.1) turned 30 deg, the vegetable at `veg_on_board` (its board's
    axes) lying along the board; a mug off the board."""
    Tb = _T(YAW, [0.5, -0.1, 0.01])
    board = FittedObject("board_1", "board", False, 0.9, _box(TEST_BOARD) @ Tb[:3, :3].T + Tb[:3, 3], Tb,
                         _box(TEST_BOARD))
    Tv = Tb @ _T(0, [veg_on_board[0], veg_on_board[1], 0.028])
    pts = _ellipsoid(TEST_VEG)
    veg = FittedObject("cucumber_1", "banana", True, 0.9, pts @ Tv[:3, :3].T + Tv[:3, 3], Tv, pts)
    Tm = _T(0, [0.3, 0.25, 0.045])
    mug = FittedObject("mug_1", "mug", False, 0.9, _box([0.08, 0.08, 0.09]) + Tm[:3, 3], Tm, _box([0.08, 0.08, 0.09]))
    model = SceneModel(np.zeros((0, 3)), np.zeros((0, 3)), np.array([0.0, 0.0, 1.0, 0.0]), [mug, board, veg])
    return model, board, veg, CanonicalFrame(Tb, np.zeros(3), TEST_BOARD)


def test_the_cut_lands_on_the_test_vegetables_corresponding_point():
    demo = _demo()
    model, board, veg, F = _scene()
    X, on = mapped_on_object(demo, model, board, F)
    assert on is not None and on.test_object.id == "cucumber_1"
    plain = retarget_poses(demo.tool_world, [DEMO_BOARD_F] * 9, F)
    R = Rotation.from_euler("z", YAW).as_matrix()
    # by hand: the test vegetable's centre plus a fifth of ITS length along its axis (the board's, turned 30 deg)
    centre = np.array([0.5, -0.1]) + (R @ [-0.04, -0.03, 0])[:2]
    cut_xy = centre + (R @ [0.2 * TEST_VEG[0], 0, 0])[:2]
    for k in np.flatnonzero(CONTACT):
        blade = X[k, :3, 3] - X[k, :3, :3] @ demo.tool_world[k, :3, :3].T @ ABOVE
        np.testing.assert_allclose(blade[:2], cut_xy, atol=1e-6)
        # the receptacle's map alone misses it by the vegetable's displacement on its board
        miss = plain[k, :3, 3] - X[k, :3, 3]
        assert np.linalg.norm(miss[:2]) > 0.05
    # heights and orientations stay the receptacle's: the cut still goes down to the board
    np.testing.assert_allclose(X[:, 2, 3], plain[:, 2, 3], atol=1e-12)
    np.testing.assert_allclose(X[:, :3, :3], plain[:, :3, :3], atol=1e-12)
    # the path starts and ends where the receptacle's map has it and eases in and out without a jump
    np.testing.assert_allclose(X[[0, -1], :3, 3], plain[[0, -1], :3, 3], atol=1e-12)
    shift = np.linalg.norm(X[:, :2, 3] - plain[:, :2, 3], axis=1)
    assert np.all(np.diff(shift[:4]) >= -1e-12) and np.all(np.diff(shift[5:]) <= 1e-12)


def test_the_same_vegetable_placement_changes_nothing_but_its_size():
    # the test vegetable where the demonstration's lay (in board NUNOCS): the shift is only the scaling of the
    # cut's offset from the vegetable's centre by the vegetable's length instead of the board's
    model, board, veg, F = _scene(veg_on_board=(0.05 * TEST_BOARD[0] / DEMO_BOARD[0], 0.02 * TEST_BOARD[1] / DEMO_BOARD[1]))
    X, on = mapped_on_object(_demo(), model, board, F)
    np.testing.assert_allclose(np.linalg.norm(on.object_shift[:2]), 0.0, atol=1e-9)
    d = 0.2 * (TEST_VEG[0] - DEMO_VEG[0] * TEST_BOARD[0] / DEMO_BOARD[0])
    np.testing.assert_allclose(np.linalg.norm(on.tool_shift[4]), abs(d), atol=1e-6)


def test_no_object_over_the_board_or_no_contact_leaves_the_receptacles_map():
    demo = _demo()
    model, board, veg, F = _scene()
    plain = retarget_poses(demo.tool_world, [DEMO_BOARD_F] * 9, F)
    model.objects.remove(veg)                      # only the mug, off the board
    X, on = mapped_on_object(demo, model, board, F)
    assert on is None
    np.testing.assert_allclose(X, plain, atol=1e-12)
    model, board, veg, F = _scene()
    none = DemoTrajectory(*[getattr(demo, f) for f in ("video", "tool", "tool_label", "anchor", "anchor_label",
                                                       "anchor_role", "times", "tool_world", "force", "has_force",
                                                       "anchor_frame")])
    X, on = mapped_on_object(none, model, board, F)
    assert on is None
    np.testing.assert_allclose(X, plain, atol=1e-12)


def test_contact_weight_is_one_in_contact_and_eases_over_approach_and_retreat():
    w = contact_weight(TIMES, CONTACT)
    np.testing.assert_allclose(w[3:6], 1.0)
    assert w[0] == 0.0 and w[-1] == 0.0 and 0 < w[1] < w[2] < 1 and 1 > w[6] > w[7] > 0
    np.testing.assert_allclose(contact_weight(TIMES, np.zeros(9, bool)), 0.0)


def test_acted_on_is_the_object_touched_most_besides_the_anchor_with_its_pieces():
    nodes = [{"node": n, "parent": p} for n, p in [("board", None), ("cucumber", None), ("knife", None),
                                                    ("right_hand", None), ("cucumber.1", "cucumber")]]
    e = lambda f, s, d, pts=None: {"frame": f, "src": s, "dst": d, "relation": "contact", "contact": True,
                                   "contact_points": pts}
    edges = [e(1, "board", "knife"), e(2, "board", "knife"), e(2, "cucumber", "knife", [[0, 0, 0], [0.02, 0, 0]]),
             e(3, "cucumber.1", "knife", [[0.04, 0, 0]]), e(1, "knife", "right_hand"), e(2, "knife", "right_hand")]
    obj, family, contact, where = acted_on(nodes, edges, "knife", "board", [0, 1, 2, 3, 4])
    assert obj == "cucumber" and family == {"cucumber", "cucumber.1"}
    assert contact.tolist() == [False, False, True, True, False]
    np.testing.assert_allclose(where[2], [0.01, 0, 0])
    np.testing.assert_allclose(where[3], [0.04, 0, 0])
    assert np.isnan(where[0]).all()


def test_the_transferred_psag_moves_the_object_its_pieces_and_the_tool_by_the_correction():
    from psag.transfer.transferred import AnchorMap, NodeShift, transfer_edges, transfer_nodes

    demo = _demo()
    model, board, veg, F = _scene()
    X, on = mapped_on_object(demo, model, board, F)
    amap = AnchorMap(DEMO_BOARD_F, F)
    row = lambda n, f, p, parent=None: {"node": n, "frame": f, "pos_world": list(p), "quat_world": [1.0, 0, 0, 0],
                                        "scale": [0.1, 0.04, 0.03], "parent": parent, "receptacle": None}
    nodes = [row("cucumber", 0, DEMO_VEG_F.world_from_object[:3, 3]), row("cucumber.1", 5, [0.09, 0.02, 0.033], "cucumber"),
             row("knife", 4, demo.tool_world[4, :3, 3]), row("right_hand", 4, [0, 0, 0.2])]
    shift = NodeShift(on, "knife", {"cucumber", "cucumber.1"}, np.arange(9))
    rows = {r["node"]: r for r in transfer_nodes(nodes, "board", F.world_from_object, amap, {}, shift)}
    assert "right_hand" not in rows
    # the object lands on the test object's centre (horizontally), its piece moves with it
    np.testing.assert_allclose(rows["cucumber"]["pos_world"][:2], veg.T[:2, 3], atol=1e-9)
    np.testing.assert_allclose(np.subtract(rows["cucumber.1"]["pos_world"], amap.point([0.09, 0.02, 0.033])),
                               on.object_shift, atol=1e-9)
    # the tool where the retargeted path has it
    np.testing.assert_allclose(rows["knife"]["pos_world"], X[4, :3, 3], atol=1e-9)
    e = {"frame": 4, "src": "cucumber", "dst": "knife", "relation": "contact", "contact": True, "closest_src": list(CUT),
         "closest_dst": list(CUT), "contact_points": [list(CUT)], "contact_normal": None, "force": None, "torque": None}
    (out,) = transfer_edges([e], set(rows), amap, shift)
    np.testing.assert_allclose(np.subtract(out["closest_src"], amap.point(CUT)), on.object_shift, atol=1e-9)
    np.testing.assert_allclose(np.subtract(out["contact_points"][0], amap.point(CUT)), on.tool_shift[4], atol=1e-6)
