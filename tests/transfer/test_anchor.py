"""The test object that stands in for the demonstration's anchor: its category at a plausible size
first, else the object of its size (retrieval among a prompt's few categories names clutter too)."""
import itertools

import numpy as np
import pytest

from psag.transfer.errors import TransferError
from psag.transfer.run import pick_anchor
from psag.transfer.scene_model import FittedObject, SceneModel

DEMO_DOUGH = np.array([0.092, 0.066, 0.023])     # the demonstration's dough (m)


def _obj(oid: str, extents) -> FittedObject:
    corners = np.array(list(itertools.product(*[(-e / 2, e / 2) for e in extents])))
    return FittedObject(oid, oid.rsplit("_", 1)[0], False, 0.9, corners, np.eye(4), corners)


def _model(*objs) -> SceneModel:
    return SceneModel(np.zeros((0, 3)), np.zeros((0, 3)), np.array([0.0, 0.0, 1.0, 0.0]), list(objs))


BOARD = _obj("board_1", (0.315, 0.229, 0.018))
FLAT_DOUGH_AS_BOARD = _obj("board_2", (0.111, 0.101, 0.028))
CUP_AS_DOUGH = _obj("dough_1", (0.13, 0.115, 0.10))         # 4 times the dough's height


def test_a_category_match_of_implausible_size_gives_way_to_the_object_of_the_anchors_size():
    got, how = pick_anchor(_model(BOARD, FLAT_DOUGH_AS_BOARD, CUP_AS_DOUGH), "dough", DEMO_DOUGH, "s")
    assert (got.id, how) == ("board_2", "size")


def test_a_category_match_of_plausible_size_wins_over_a_closer_size():
    dough = _obj("dough_1", (0.12, 0.1, 0.035))               # larger than board_2, within 1.6 x
    got, how = pick_anchor(_model(BOARD, FLAT_DOUGH_AS_BOARD, dough), "dough", DEMO_DOUGH, "s")
    assert (got.id, how) == ("dough_1", "category")


def test_the_category_at_any_size_when_nothing_is_of_the_anchors_size():
    got, how = pick_anchor(_model(BOARD, CUP_AS_DOUGH), "dough", DEMO_DOUGH, "s")
    assert (got.id, how) == ("dough_1", "category, not its size")
    with pytest.raises(TransferError, match=r"no 'dough' \(nor an object of its size.*board_1\)"):
        pick_anchor(_model(BOARD), "dough", DEMO_DOUGH, "s")


def test_a_flat_anchor_thinner_in_the_cell_than_in_the_video_is_still_of_its_size():
    # the ci slicing trial: the video's board came out 4 cm thick, the cell's 1.9 cm (its top seen from above,
    # cut off above the table); retrieval named the board a pizza and a lying bottle the board. A thickness
    # known to within ~2 cm is not a factor of two in size: the board-sized object stands in, not the bottle.
    demo_board = np.array([0.41, 0.33, 0.04])
    board_as_pizza = _obj("pizza_1", (0.346, 0.282, 0.019))
    bottle_as_board = _obj("board_1", (0.201, 0.089, 0.044))
    pizza = _obj("pizza_2", (0.119, 0.115, 0.018))
    got, how = pick_anchor(_model(board_as_pizza, pizza, bottle_as_board), "board", demo_board, "s")
    assert (got.id, how) == ("pizza_1", "size")
    # a factor of two on a large extent is still refused
    half_board = _obj("pizza_1", (0.17, 0.14, 0.019))
    got, how = pick_anchor(_model(half_board, bottle_as_board), "board", demo_board, "s")
    assert (got.id, how) == ("board_1", "category, not its size")


def _at(obj: FittedObject, xyz) -> FittedObject:
    T = np.eye(4)
    T[:3, 3] = xyz
    return FittedObject(obj.id, obj.category, obj.deformable, obj.similarity, obj.points + xyz, T, obj.model)


def test_of_several_cups_the_one_the_robot_tool_starts_over_is_the_receptacle():
    # the default tall-cup scene: the prompt says "cup", and retrieval names the glass, the mug beside it and
    # an apple cups; the mug (a cup of the demonstration cup's size more than the narrow, tall glass is) lies
    # 30 cm from where the carton starts, the glass under it
    demo_cup = np.array([0.09, 0.10, 0.11])
    glass = _at(_obj("cup_1", (0.084, 0.080, 0.120)), (0.571, 0.0, 0.057))
    mug = _at(_obj("cup_2", (0.104, 0.106, 0.097)), (0.234, 0.147, 0.042))
    apple = _at(_obj("cup_3", (0.067, 0.065, 0.056)), (0.70, 0.198, 0.036))
    model = _model(mug, glass, apple)
    assert pick_anchor(model, "cup", demo_cup, "s")[0].id == "cup_2"                 # by size alone
    got, how = pick_anchor(model, "cup", demo_cup, "s", near=np.array([0.415, -0.06, 0.37]))
    assert (got.id, how) == ("cup_1", "category")
    # nearness chooses among the plausible sizes only: a cup-named board under the start stays out
    tray = _at(_obj("cup_4", (0.40, 0.30, 0.02)), (0.42, -0.05, 0.01))
    assert pick_anchor(_model(mug, glass, tray), "cup", demo_cup, "s", near=np.array([0.415, -0.06, 0.37]))[0].id == "cup_1"
