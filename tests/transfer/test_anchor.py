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
