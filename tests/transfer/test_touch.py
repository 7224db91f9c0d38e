"""A cut keeps the PSAG's contact between its tool and the receptacle: the robot's blade ends on the test
board's top, wherever the mapped path put it (a few millimetres high, or into the board)."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from psag.robot.geometry import ShapeSpec, lowest_z
from psag.transfer.nunocs import CanonicalFrame
from psag.transfer.retarget import DemoTrajectory, divided, touches
from psag.transfer.touch import lowered_onto, support_contact

BLADE = [ShapeSpec("box", (("half_extents", (0.07, 0.001, 0.03)),))]
TOP = 0.0155


def _path(z_edge):
    """Knife poses (edge down, blade along x) whose edge heights are z_edge."""
    X = np.tile(np.eye(4), (len(z_edge), 1, 1))
    X[:, :3, :3] = Rotation.from_euler("x", np.pi).as_matrix()      # tool z down: the edge is the lowest
    X[:, :3, 3] = np.c_[np.zeros(len(z_edge)), np.zeros(len(z_edge)), np.asarray(z_edge) + 0.03]
    return X


@pytest.mark.parametrize("offset", [0.006, -0.010])   # the mapped cut 6 mm high, or 1 cm into the board
def test_the_blade_ends_on_the_board_at_the_contact_frames_and_the_path_ends_are_kept(offset):
    t = np.arange(10) * 0.2
    edge = np.array([0.12, 0.08, 0.05, TOP, TOP - 0.002, TOP, TOP + 0.001, 0.05, 0.08, 0.12])
    edge[3:7] += offset
    edge[5] += 0.004
    contact = np.array([0, 0, 0, 1, 1, 0, 1, 0, 0, 0], bool)      # a frame without contact in between
    X0 = _path(edge)
    X, dz = lowered_onto(X0, t, BLADE, contact, TOP)
    low = np.array([lowest_z(BLADE, x) for x in X])
    # on the board from the first to the last contact, the frame between them too (its pose rose 4 mm)
    np.testing.assert_allclose(low[3:7], TOP, atol=1e-9)
    # the path starts and ends where it was; only heights change
    assert dz[0] == 0.0 and dz[-1] == 0.0
    np.testing.assert_allclose(X[:, :3, :3], X0[:, :3, :3])
    np.testing.assert_allclose(X[:, :2, 3], X0[:, :2, 3])
    # the approach eases in: it moves monotonically toward the first contact's correction
    assert np.all(np.diff(np.abs(dz[:4])) >= 0)


def test_no_contact_keeps_the_path():
    X0 = _path(np.linspace(0.1, 0.02, 5))
    X, dz = lowered_onto(X0, np.arange(5.0), BLADE, np.zeros(5, bool), TOP)
    np.testing.assert_array_equal(X, X0)
    assert not dz.any()


# the test board's level frame: its centre 7.75 mm up, 1.55 cm thick, so its top at TOP
BOARD = CanonicalFrame(np.array([[1.0, 0, 0, 0.5], [0, 1, 0, 0], [0, 0, 1, TOP / 2], [0, 0, 0, 1]]), np.zeros(3),
                       np.array([0.3, 0.18, TOP]))


def _demo(family, role="receptacle", contact=(0, 1, 1, 0)):
    F = CanonicalFrame(np.eye(4), np.zeros(3), np.array([0.3, 0.2, 0.02]))
    return DemoTrajectory("v", "knife", "knife", "board", "board", role, np.arange(4.0), np.tile(np.eye(4), (4, 1, 1)),
                          np.zeros((4, 3)), False, F, "cucumber_1", "cucumber", F, frozenset(family),
                          np.ones(4, bool), None, np.arange(4), np.asarray(contact, bool), len(family) > 1)


def _rt(demo, matched="category"):
    from psag.transfer.run import Retargeted

    class Anchor:
        id = "board_1"
    return Retargeted(demo, Anchor(), matched, BOARD, demo.tool_world)


def test_only_a_cut_on_a_receptacle_it_touches_keeps_the_contact():
    sc = support_contact(_rt(_demo({"cucumber_1", "cucumber_2"})))
    assert sc is not None and sc.receptacle == "board_1" and sc.top_z == pytest.approx(TOP, abs=1e-12)
    np.testing.assert_array_equal(sc.contact, [0, 1, 1, 0])
    assert support_contact(_rt(_demo({"cucumber_1"}))) is None                    # nothing divided: a press
    assert support_contact(_rt(_demo({"cucumber_1", "c2"}, role="object"))) is None
    assert support_contact(_rt(_demo({"cucumber_1", "c2"}, contact=(0, 0, 0, 0)))) is None
    # a test object standing in for the board by its size only (the ci pizza scene's board seen as a pizza)
    assert support_contact(_rt(_demo({"cucumber_1", "c2"}), matched="size")) is None
    # of its category though not of the demonstration's size (the ci banana's board): still the board
    assert support_contact(_rt(_demo({"cucumber_1", "c2"}), matched="category, not its size")) is not None


def test_touches_reads_the_psag_contact_edges_either_way_round():
    edges = [{"frame": 3, "src": "board", "dst": "knife", "relation": "contact", "contact": True},
             {"frame": 4, "src": "knife", "dst": "board", "relation": "contact", "contact": True},
             {"frame": 5, "src": "knife", "dst": "board", "relation": "contact", "contact": False},
             {"frame": 6, "src": "knife", "dst": "cucumber", "relation": "contact", "contact": True}]
    np.testing.assert_array_equal(touches(edges, "knife", "board", [2, 3, 4, 5, 6]), [0, 1, 1, 0, 0])


def test_a_piece_seen_after_the_tool_touches_the_object_makes_it_a_cut():
    rows = lambda node, label, frames, parent=None: [{"node": node, "label": label, "frame": f, "parent": parent}
                                                     for f in frames]
    veg = rows("cucumber_4", "cucumber", range(10))
    # the hierarchy attached the piece
    assert divided(veg + rows("cucumber_6", "cucumber", range(6, 10), "cucumber_4"), "cucumber_4",
                   {"cucumber_4", "cucumber_6"}, [3, 4, 5])
    # it left it unattached (the ci PSAG): still a piece, seen only after the knife touched the cucumber
    assert divided(veg + rows("cucumber_6", "cucumber", range(6, 10)), "cucumber_4", {"cucumber_4"}, [3, 4, 5])
    # a second cucumber there from the start is another cucumber; a press divides nothing
    assert not divided(veg + rows("cucumber_6", "cucumber", range(10)), "cucumber_4", {"cucumber_4"}, [3, 4, 5])
    assert not divided(rows("dough", "dough", range(10)), "dough", {"dough"}, [2, 3])
    assert not divided(veg, "cucumber_4", {"cucumber_4"}, [])
