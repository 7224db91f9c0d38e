"""Whole graphs of hand-built scenes: edge cases as documented, Parquet round trip, receptacle frame, pieces."""
import numpy as np
import pyarrow.parquet as pq
import pytest

from psag.contracts import EDGES, NODES, SUBTASKS
from psag.graph import tables
from psag.graph.build import build_graph
from psag.graph.config import GraphConfig
from psag.graph.errors import GraphError
from psag.geometry import pose_matrix
from tests.graph.retriever import exact_retriever
from tests.graph.scenes import box_points, cutting_scene, observation

CFG = GraphConfig(contact_threshold_m=0.005)


def test_a_scene_without_a_hand_is_an_error_naming_the_video():
    frames = [{k: v for k, v in f.items() if k != "right_hand"} for f in cutting_scene(3)]
    with pytest.raises(GraphError, match="'nohand'.*no hand"):
        build_graph(observation(frames, "nohand"), CFG, exact_retriever(), progress=False)


def test_a_hand_that_touches_nothing_gives_an_empty_valid_graph(tmp_path):
    frames = [{"right_hand": box_points((0, 0, 0.3), (0.05, 0.04, 0.32)), "mug": box_points((0.2, 0.2, 0), (0.26, 0.26, 0.09))}
              for _ in range(4)]
    g = build_graph(observation(frames), CFG, exact_retriever(), progress=False)
    assert set(g.hierarchy.levels) == {"right_hand"} and g.hierarchy.dropped == ["mug"]
    EDGES.write(tables.edge_rows(g), tmp_path / "edges.parquet")
    SUBTASKS.write(tables.subtask_rows(g), tmp_path / "subtasks.parquet")
    assert EDGES.read(tmp_path / "edges.parquet").num_rows == 0
    sub = SUBTASKS.read(tmp_path / "subtasks.parquet").to_pylist()
    assert [(s["start_frame"], s["end_frame"], s["trigger"]) for s in sub] == [(0, 4, "start")]


def test_parquet_round_trips_through_the_schemas(tmp_path):
    g = build_graph(observation(cutting_scene()), CFG, exact_retriever(), progress=False)
    rows = {"nodes": tables.node_rows(g), "edges": tables.edge_rows(g), "subtasks": tables.subtask_rows(g)}
    for contract in (NODES, EDGES, SUBTASKS):
        path = contract.write(rows[contract.name], tmp_path / f"{contract.name}.parquet")
        back = contract.read(path)
        assert back.schema.equals(contract.schema, check_metadata=False)
        assert back.to_pylist() == contract.build(rows[contract.name]).to_pylist()
        assert pq.read_schema(path).metadata[b"psag.table"] == contract.name.encode()
    edges = EDGES.read(tmp_path / "edges.parquet").to_pylist()
    assert all(e["force"] is None and e["torque"] is None for e in edges)
    kc = [e for e in edges if {e["src"], e["dst"]} == {"cucumber", "knife"} and e["contact"]]
    assert sorted({e["frame"] for e in kc}) == [4, 5, 6, 7]
    # nodes carry their retrieved shape (the library's row: this retriever's library is sorted by category)
    nodes = NODES.read(tmp_path / "nodes.parquet").to_pylist()
    for r in nodes:
        if r["node"] == "right_hand":
            assert r["shape_category"] is None and r["shape_index"] is None
        else:
            assert r["shape_category"] == r["node"] and r["shape_index"] == ["board", "cucumber", "knife"].index(r["node"])
            assert 0.0 < r["shape_similarity"] <= 1.0 + 1e-6
    # subtasks carry their goal: the contacts at the first frame of the next subtask
    subs = SUBTASKS.read(tmp_path / "subtasks.parquet").to_pylist()
    truth = {t: {frozenset((e["src"], e["dst"])) for e in edges if e["frame"] == t and e["contact"]} for t in range(8)}
    for s in subs:
        assert s["goal_frame"] == min(s["end_frame"], 7)
        assert {frozenset(p) for p in s["goal_contacts"]} == truth[s["goal_frame"]]
    assert subs[0]["goal_contacts"] == [["knife", "right_hand"]]


def test_receptacle_frame_poses_compose_back_to_world():
    frames = cutting_scene()
    for t, f in enumerate(frames):
        if t >= 5:
            f["cucumber"] = f["cucumber"] + [0.0, 0.0, 0.01]
    g = build_graph(observation(frames), CFG, exact_retriever(), progress=False)
    assert g.hierarchy.receptacle == "board"
    rows = tables.node_rows(g)
    board = {r["frame"]: r for r in rows if r["node"] == "board"}
    for r in rows:
        Tw = pose_matrix(r["pos_world"], r["quat_world"])
        Tr = pose_matrix(r["pos_receptacle"], r["quat_receptacle"])
        Tb = pose_matrix(board[r["frame"]]["pos_world"], board[r["frame"]]["quat_world"])
        np.testing.assert_allclose(Tb @ Tr, Tw, atol=1e-8)   # quaternion round trips
        assert max(r["size_nunocs"]) == pytest.approx(1.0)


def test_a_cut_makes_pieces_linked_to_their_parent():
    frames = cutting_scene(8)
    whole = frames[0]["cucumber"]
    for t in range(6, 8):
        del frames[t]["cucumber"]
        frames[t]["cucumber.1"] = whole[whole[:, 0] < -0.002]
        frames[t]["cucumber.2"] = whole[whole[:, 0] > 0.002]
    g = build_graph(observation(frames), CFG, exact_retriever(), progress=False)
    assert g.parents == {"cucumber.1": "cucumber", "cucumber.2": "cucumber"}
    assert g.splits == {6: [("cucumber", "cucumber.1"), ("cucumber", "cucumber.2")]}
    assert [s.trigger for s in g.subtasks] == ["start", "contact_made", "contact_made", "split"]
    assert [s.start for s in g.subtasks] == [0, 2, 4, 6]
    split_rows = [e for e in tables.edge_rows(g) if e["relation"] == "split"]
    assert {(e["src"], e["dst"], e["frame"]) for e in split_rows} == {("cucumber", "cucumber.1", 6), ("cucumber", "cucumber.2", 6)}
    assert {r["node"]: r["parent"] for r in tables.node_rows(g) if r["parent"]} == {"cucumber.1": "cucumber", "cucumber.2": "cucumber"}


def test_a_node_s_category_is_the_detected_one_and_its_shape_the_nearest_of_that_category():
    """The detector calls the cucumber-shaped track a board ('board_4'): the node is a board (the
    library's board shape), the search recorded as the detected category's; the knife, detected as
    'spatula' (a user's own label, not in the library), is retrieved from the whole library and says so."""
    rename = {"cucumber": "board_4", "knife": "spatula"}
    frames = [{rename.get(k, k): v for k, v in f.items()} for f in cutting_scene()]
    g = build_graph(observation(frames), CFG, exact_retriever(), progress=False)
    assert g.labels["board_4"] == "board"
    assert g.retrieval["board_4"] | {"similarity": None} == {
        "category": "board", "library_index": 0, "similarity": None, "deformable": False,
        "detected": "board", "searched": "detected category"}
    free = build_graph(observation(cutting_scene()), CFG, exact_retriever(), progress=False)
    assert free.labels["cucumber"] == "cucumber"          # the same points, detected as what they are
    assert g.retrieval["spatula"]["detected"] == "spatula" and g.retrieval["spatula"]["searched"] == "whole library"
    assert g.labels["spatula"] == "knife"


def test_an_object_coming_into_view_out_of_another_is_no_piece_of_it():
    from psag.graph.build import base_label
    frames = cutting_scene(6)
    for t in range(3, 6):                       # 'water' appears where the cucumber is
        frames[t]["water"] = frames[t]["cucumber"][::2] + [0.0, 0.0, 0.001]
    g = build_graph(observation(frames), CFG, exact_retriever(), progress=False)
    assert g.parents == {} and g.splits == {}
    assert base_label("cucumber.2") == "cucumber" and base_label("pizza_8") == "pizza" and base_label("right_hand") == "right_hand"


def test_v3_rows_carry_the_cut_s_pieces_the_contact_distribution_and_what_a_twin_needs(tmp_path):
    frames = cutting_scene(8)
    whole = frames[0]["cucumber"]
    for t in range(6, 8):
        del frames[t]["cucumber"]
        frames[t]["cucumber.1"] = whole[whole[:, 0] < -0.002]
        frames[t]["cucumber.2"] = whole[whole[:, 0] > 0.002]
    g = build_graph(observation(frames), CFG, exact_retriever(), progress=False)
    nodes, edges, subs = tables.node_rows(g), tables.edge_rows(g), tables.subtask_rows(g)
    cut = [s for s in subs if s["trigger"] == "split"]
    assert [s["expected_pieces"] for s in cut] == [3]                     # the body and its two pieces
    assert all(s["expected_pieces"] is None for s in subs if s["trigger"] != "split")
    for e in edges:
        if e.get("contact_points"):
            assert len(e["contact_weights"]) == len(e["contact_points"])
            assert sum(e["contact_weights"]) == pytest.approx(1.0, abs=1e-5)
    keys = {s["start_frame"] for s in subs} | {s["goal_frame"] for s in subs}
    cuc = [r for r in nodes if r["node"] == "cucumber"]
    assert cuc[0]["material"] == "cucumber" and cuc[0]["pose_frame"] == "table"
    assert {r["frame"] for r in cuc if r["points"] is not None} == {r["frame"] for r in cuc if r["frame"] in keys} | {0, 5}
    # a 12 x 4 x 4 cm box of cucumber (950 kg/m^3): the mass of its hull, its centre at the node origin
    assert cuc[0]["mass_kg"] == pytest.approx(950 * 0.12 * 0.04 * 0.04, rel=0.02)
    np.testing.assert_allclose(cuc[0]["com_node"], [0, 0, 0], atol=2e-3)
    knife = [r for r in nodes if r["node"] == "knife"][0]
    assert knife["material"] is None and knife["points"] is None and knife["mass_kg"] > 0
    assert NODES.read(NODES.write(nodes, tmp_path / "n.parquet")).num_rows == len(nodes)
