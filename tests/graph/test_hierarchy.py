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
    # a still cucumber is kept but passes nothing on
    assert propagate(["hand"], pairs, 3, expand={"knife"}) == {"hand": 0, "knife": 1, "cucumber": 2}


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
    # board: touched only by the still cucumber (the knife rests on it unmoving), which passes nothing on;
    # mug/table likewise
    assert h.levels == {"right_hand": 0, "knife": 1, "cucumber": 2}
    assert h.roles == {"right_hand": "hand", "knife": "tool", "cucumber": "object"}
    assert set(h.dropped) == {"board", "mug", "table"}


def test_a_moved_object_pulls_in_its_support_as_receptacle():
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
    h = build_hierarchy(["h", "k", "o", "r", "x"], ["h"], cf, dynamic={"k", "o"}, max_level=3)
    assert h.roles == {"h": "hand", "k": "tool", "o": "object", "r": "receptacle"}
    assert h.levels == {"h": 0, "k": 1, "o": 2, "r": 3}     # x, still and brushed once, is a distractor
    assert h.dropped == ["x"]
    h = build_hierarchy(["h", "k", "o", "r", "x"], ["h"], cf, dynamic={"k", "o", "x"}, max_level=3)
    assert h.roles["x"] == "other"                          # one that moves stays, without a role


def test_a_deforming_object_passes_interaction_on_to_its_support():
    frames = cutting_scene()
    base = frames[0]["cucumber"]
    for t in range(5, 8):                     # pressed flat: 40 mm high -> 24 mm, spreading along x
        squashed = base.copy()
        squashed[:, 2] = 0.015 + (squashed[:, 2] - 0.015) * 0.6
        squashed[:, 0] *= 1.3
        frames[t]["cucumber"] = squashed
        for pressing in ("knife", "right_hand"):        # the knife follows the top down (contact lasts)
            frames[t][pressing] = frames[t][pressing] - [0.0, 0.0, 0.016]
    cfg = GraphConfig(contact_threshold_m=0.005, levels=3)
    g = build_graph(observation(frames), cfg, exact_retriever(), progress=False)
    assert g.hierarchy.levels.get("board") == 3 and g.hierarchy.roles["board"] == "receptacle"
    assert "table" not in g.hierarchy.levels and "mug" not in g.hierarchy.levels


def test_the_object_is_the_dynamic_partner_of_the_tool_before_a_longer_still_one():
    cf = {frozenset(("h", "carton")): set(range(10)), frozenset(("carton", "table")): set(range(6)),
          frozenset(("carton", "water")): {6, 7}, frozenset(("water", "cup")): {8, 9}}
    h = build_hierarchy(["h", "carton", "table", "water", "cup"], ["h"], cf, dynamic={"carton", "water"}, max_level=3,
                        support="table")
    assert h.roles == {"h": "hand", "carton": "tool", "water": "object", "cup": "receptacle", "table": "support"}


def test_the_object_is_the_material_the_tool_moves_before_a_longer_touched_moving_body():
    """Perceived depth drifts a still cup by a centimetre or two (dynamic); the carton's lip passes over
    its rim for longer than it touches the poured water: the water, material, is the object."""
    cf = {frozenset(("h", "carton")): set(range(12)), frozenset(("carton", "cup")): {3, 4, 5, 6},
          frozenset(("carton", "water")): {8, 9, 10}, frozenset(("water", "cup")): {9, 10, 11}}
    names = ["h", "carton", "water", "cup"]
    h = build_hierarchy(names, ["h"], cf, dynamic={"carton", "water", "cup"}, max_level=3, material={"water"})
    assert h.roles == {"h": "hand", "carton": "tool", "water": "object", "cup": "receptacle"}
    h = build_hierarchy(names, ["h"], cf, dynamic={"carton", "water", "cup"}, max_level=3)
    assert h.roles["cup"] == "object"          # without categories, the longest touched moving body


def test_only_contacts_lasting_a_few_frames_persist():
    from psag.graph.hierarchy import persistent_frames
    assert persistent_frames({1, 2, 3, 7, 9, 10}, 2) == {1, 2, 3, 9, 10}
    assert persistent_frames({1, 2, 3, 7, 9, 10}, 3) == {1, 2, 3}
    assert persistent_frames({4}, 1) == {4} and persistent_frames(set(), 3) == set()


def test_a_contact_flickering_about_the_threshold_persists_across_one_frame_gaps():
    from psag.graph.hierarchy import persistent_frames
    # cutting_avocado's hand and knife on the ci profile: within the threshold at 1, 3 and 9, 10, 12, 14
    frames = {1, 3, 9, 10, 12, 14}
    assert persistent_frames(frames, 3) == set()                     # never 3 frames in a row
    assert persistent_frames(frames, 3, max_gap=1) == {9, 10, 12, 14}   # 4 of 6 frames: one contact
    assert persistent_frames({1, 3}, 3, max_gap=1) == set()          # two touches are still a brush
    assert persistent_frames({2, 5, 8}, 3, max_gap=1) == set()       # one frame in three is not a contact
    assert persistent_frames({2, 5, 8}, 3, max_gap=2) == {2, 5, 8}


def test_a_hand_whose_grip_flickers_over_the_threshold_still_holds_the_tool():
    """The hand grips the knife from frame 2 on, but in frames 3 and 5 its cloud lies 8 mm off (over
    the 5 mm threshold): with gaps of one frame allowed the grip lasts, strictly it never does."""
    frames = cutting_scene()
    for t in (3, 5):
        frames[t]["right_hand"] = frames[t]["right_hand"] + [0.0, 0.0, 0.008]
    obs = observation(frames)
    h = build_graph(obs, GraphConfig(contact_threshold_m=0.005, levels=3), exact_retriever(), progress=False).hierarchy
    assert h.roles.get("knife") == "tool" and h.roles.get("cucumber") == "object"
    strict = GraphConfig(contact_threshold_m=0.005, levels=3, contact_gap_frames=0)
    h0 = build_graph(obs, strict, exact_retriever(), progress=False).hierarchy
    assert "knife" not in h0.levels and h0.levels == {"right_hand": 0}


def test_a_jittering_still_object_is_still_and_a_carried_one_moves():
    from psag.graph.hierarchy import cloud_motion, frame_jitter, is_dynamic
    from tests.graph.scenes import box_points
    rng = np.random.default_rng(0)
    box = box_points((0, 0, 0), (0.06, 0.06, 0.09))
    # perceived depth: every frame's cloud is off by ~1 cm (residual scale drift), the same for both
    jitter = rng.normal(scale=0.01, size=(40, 3))
    still = [box + j for j in jitter]
    carried = [box + j + [0.004 * t, 0, 0] for t, j in enumerate(jitter)]     # 16 cm across the clip
    assert cloud_motion(still) > 0.005                                         # a plain threshold is fooled
    assert 0.005 < frame_jitter(still) < 0.02 and abs(frame_jitter(carried) - frame_jitter(still)) < 1e-9
    assert not is_dynamic(still, 0.005, 9.0)
    assert is_dynamic(carried, 0.005, 9.0)
    # without noise the factor changes nothing: a steady motion has no jitter
    assert frame_jitter([box + [0.004 * t, 0, 0] for t in range(10)]) < 1e-9


def test_a_tool_sawing_a_few_frames_per_stroke_moves_against_the_scene_noise_floor():
    from psag.graph.hierarchy import cloud_motion, frame_jitter, is_dynamic, scene_jitter
    from tests.graph.scenes import box_points
    rng = np.random.default_rng(1)
    box = box_points((0, 0, 0), (0.06, 0.06, 0.09))
    # ground-truth-like clouds: still objects jitter by ~1 mm (occlusion, sampling); a knife saws
    # +-12 mm at 3.5 frames per stroke while going down 3 cm: its second differences are its motion
    still = [[box + rng.normal(scale=0.001, size=3) for _ in range(15)] for _ in range(4)]
    t = np.arange(15)
    saw = [box + [0.012 * np.sin(2 * np.pi * k / 3.5), 0, -0.002 * k] for k in t]
    assert cloud_motion(saw) < 7.0 * frame_jitter(saw)            # its own jitter hides the motion
    floor = scene_jitter(still + [saw])
    assert floor < 0.003                                          # the median object's: a still one's
    assert is_dynamic(saw, 0.005, 7.0, floor) and not is_dynamic(saw, 0.005, 7.0)
    assert not any(is_dynamic(s, 0.005, 7.0, floor) for s in still)
    assert scene_jitter([still[0][:2]]) is None                   # too few frames to tell jitter


def test_a_one_frame_brush_of_the_hand_against_a_distractor_pulls_nothing_in():
    frames = cutting_scene()
    for t, f in enumerate(frames):                      # the mug moves (is dynamic) and the hand brushes it at frame 1
        f["mug"] = f["mug"] + [0.0, 0.0, 0.002 * t]
    lo = frames[1]["right_hand"].min(0)
    frames[1]["mug"] = frames[1]["mug"] - frames[1]["mug"].min(0) + lo + [0.061, 0.0, 0.0]   # 1 mm from the hand
    cfg = GraphConfig(contact_threshold_m=0.005, levels=3, contact_min_frames=3)
    g = build_graph(observation(frames), cfg, exact_retriever(), progress=False)
    assert "mug" not in g.hierarchy.levels and g.hierarchy.levels["cucumber"] == 2
    kept = build_graph(observation(frames), GraphConfig(contact_threshold_m=0.005, levels=3, contact_min_frames=1),
                       exact_retriever(), progress=False)
    assert kept.hierarchy.levels.get("mug") == 1                       # what a single frame would have done


def test_the_anchoring_support_passes_nothing_on_though_its_points_drift():
    from tests.graph.scenes import box_points
    table = box_points((-0.3, -0.3, -0.02), (0.3, 0.3, 0.0), 0.01)
    mug = box_points((0.2, 0.2, 0.0), (0.26, 0.26, 0.09))
    hand = box_points((-0.03, -0.02, 0.002), (0.03, 0.02, 0.022))        # resting on the table, 2 mm above
    # perceived depth drifts the table and what stands on it by 2 mm a frame: a steady "motion"
    frames = [{"table": table + [0, 0, 0.002 * t], "mug": mug + [0, 0, 0.002 * t], "hand": hand + [0, 0.01 * t, 0.002 * t]}
              for t in range(8)]
    cfg = GraphConfig(contact_threshold_m=0.005, levels=3)
    loose = build_graph(observation(frames), cfg, exact_retriever(), progress=False).hierarchy
    assert "table" in loose.dynamic and loose.levels.get("mug") == 2                 # the drift passes it on
    obs = observation(frames)
    obs.anchored = True                                                             # table = the world's z = 0
    h = build_graph(obs, cfg, exact_retriever(), progress=False).hierarchy
    assert "table" not in h.dynamic and h.levels == {"hand": 0, "table": 1}


def test_the_tool_is_what_the_hand_moves_not_the_board_it_leans_on():
    """slicing_pizza as perceived: the hand touches the board a frame longer than the wheel it holds;
    the wheel moves 20 cm, the board (depth noise) 4 cm; the pizza is cut (a piece), the board holds it."""
    cf = {frozenset(("hand", "board")): set(range(30, 50)), frozenset(("hand", "slicer")): set(range(0, 19)),
          frozenset(("slicer", "board")): set(range(16, 45)), frozenset(("slicer", "pizza")): set(range(20, 48)),
          frozenset(("board", "pizza")): set(range(60)), frozenset(("board", "table")): set(range(60)),
          frozenset(("pizza.1", "board")): set(range(43, 60))}
    moved = {"hand": 0.38, "board": 0.047, "slicer": 0.22, "pizza": 0.058, "pizza.1": 0.03, "table": 0.0}
    dyn = {"hand", "board", "slicer", "pizza", "pizza.1"}
    names = ["hand", "board", "slicer", "pizza", "pizza.1", "table"]
    h = build_hierarchy(names, ["hand"], cf, dyn, 3, {"pizza.1": "pizza"}, moved, support="table")
    assert h.roles == {"hand": "hand", "slicer": "tool", "pizza": "object", "pizza.1": "object",
                       "board": "receptacle", "table": "support"}
    assert h.receptacle == "board"


def test_a_still_object_the_hand_brushes_is_a_dropped_distractor_and_a_hand_can_be_the_receptacle():
    """cutting_avocado: the left hand holds the avocado the knife cuts; the right hand rests on the
    board once; the board never moves."""
    cf = {frozenset(("right", "knife")): set(range(60)), frozenset(("right", "board")): set(range(10, 20)),
          frozenset(("knife", "avocado")): set(range(20, 50)), frozenset(("left", "avocado")): set(range(60)),
          frozenset(("knife", "board")): {44, 45, 46}}
    moved = {"right": 0.3, "left": 0.05, "knife": 0.25, "board": 0.002, "avocado": 0.04}
    h = build_hierarchy(["right", "left", "knife", "board", "avocado", "apple"], ["right", "left"], cf,
                        {"knife", "avocado", "right", "left"}, 3, {}, moved, support="table")
    assert h.roles == {"right": "hand", "left": "receptacle", "knife": "tool", "avocado": "object"}
    assert h.dropped == ["apple", "board"]


def _rolling_scene(dough_label: str) -> list[dict[str, np.ndarray]]:
    """A pin rolled to and fro over a block of dough on a board (the hand on the pin from the start);
    the block's points do not change at all: what perception shows of a dough under its pin."""
    from tests.graph.scenes import box_points
    table = box_points((-0.3, -0.3, -0.02), (0.3, 0.3, 0.0), 0.01)
    board = box_points((-0.1, -0.08, 0.0), (0.1, 0.08, 0.015))
    dough = box_points((-0.04, -0.04, 0.015), (0.04, 0.04, 0.04))
    frames = []
    for t in range(8):
        x = 0.02 * np.sin(t)
        pin = box_points((x - 0.015, -0.06, 0.04), (x + 0.015, 0.06, 0.07))
        hand = box_points((x - 0.02, 0.03, 0.07), (x + 0.02, 0.06, 0.09))
        frames.append({"table": table, "board": board, dough_label: dough, "rolling_pin": pin, "right_hand": hand})
    return frames


def test_material_a_tool_moves_over_passes_interaction_on_and_a_rigid_body_does_not():
    """The dough (a deformable category) under the moving pin is deformed by it though its points stay:
    it reaches its board, the receptacle. The same block detected as a mug (rigid) stops there."""
    from psag.graph.build import interactions
    cfg = GraphConfig(contact_threshold_m=0.005, levels=3)
    h = interactions(observation(_rolling_scene("dough")), cfg, progress=False).hierarchy
    assert "dough" in h.dynamic
    assert h.levels == {"right_hand": 0, "rolling_pin": 1, "dough": 2, "board": 3}
    assert h.roles == {"right_hand": "hand", "rolling_pin": "tool", "dough": "object", "board": "receptacle"}
    h = interactions(observation(_rolling_scene("mug")), cfg, progress=False).hierarchy
    assert "mug" not in h.dynamic and "board" in h.dropped
