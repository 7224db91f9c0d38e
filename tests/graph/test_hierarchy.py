"""Objects of interest and their roles on a hand-built cutting scene with known answers."""
import numpy as np

from psag.graph.build import build_graph
from psag.graph.config import GraphConfig
from psag.graph.hierarchy import build_hierarchy, motion, propagate
from tests.graph.retriever import exact_retriever
from tests.graph.scenes import cutting_scene, observation


def test_levels_propagate_from_the_hand_and_stop_at_the_limit():
    pairs = {frozenset(p) for p in (("hand", "knife"), ("knife", "cucumber"), ("cucumber", "board"), ("board", "table"))}
    assert propagate(["hand"], pairs, 3) == {"hand": 0, "knife": 1, "cucumber": 2, "board": 3}
    assert propagate(["hand"], pairs, 1) == {"hand": 0, "knife": 1}


def test_motion_is_zero_for_a_still_object_seen_partly_and_the_shift_for_a_moved_one():
    from tests.graph.scenes import box_points
    full = box_points((0, 0, 0), (0.1, 0.1, 0.1))
    half = full[full[:, 0] < 0.05]                                  # occluded: half of it seen
    assert motion([{"o": full}, {"o": half}], "o") == 0.0
    lifted = motion([{"o": full}, {"o": full + [0, 0, 0.03]}], "o")
    assert 0.01 < lifted <= 0.03                                    # a 3 cm lift is seen, never more than it was


def test_cutting_scene_keeps_the_chain_and_drops_resting_distractors():
    cfg = GraphConfig(contact_threshold_m=0.005, levels=3)
    g = build_graph(observation(cutting_scene()), cfg, exact_retriever(), progress=False)
    h = g.hierarchy
    # board: resting contact with the still cucumber only -> not an interaction; mug/table likewise
    assert h.levels == {"right_hand": 0, "knife": 1, "cucumber": 2}
    assert h.roles == {"right_hand": "hand", "knife": "tool", "cucumber": "object"}
    assert set(h.dropped) == {"board", "mug", "table"}


def test_an_active_object_pulls_in_its_resting_support_as_receptacle():
    frames = cutting_scene()
    for t, f in enumerate(frames):                                  # the knife lifts the cucumber off the board
        if t >= 5:
            f["cucumber"] = f["cucumber"] + [0.0, 0.0, 0.01]
    cfg = GraphConfig(contact_threshold_m=0.005, levels=3)
    g = build_graph(observation(frames), cfg, exact_retriever(), progress=False)
    assert g.hierarchy.levels["board"] == 3 and g.hierarchy.roles["board"] == "receptacle"
    assert "mug" not in g.hierarchy.levels
    cfg2 = GraphConfig(contact_threshold_m=0.005, levels=2)
    assert "board" not in build_graph(observation(frames), cfg2, exact_retriever(), progress=False).hierarchy.levels


def test_build_hierarchy_roles_from_contact_durations():
    cf = {frozenset(("h", "k")): set(range(10)), frozenset(("k", "o")): set(range(4, 10)),
          frozenset(("o", "r")): set(range(10)), frozenset(("h", "x")): {3}}
    present = {p: set(range(10)) for p in cf}
    h = build_hierarchy(["h", "k", "o", "r", "x"], ["h"], cf, present, active={"k", "o"}, max_level=3)
    assert h.roles == {"h": "hand", "k": "tool", "o": "object", "r": "receptacle", "x": "other"}
    assert h.levels == {"h": 0, "k": 1, "x": 1, "o": 2, "r": 3}
