"""PSAG Parquet contracts: round trip, and each kind of broken file named with file and column."""
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from psag.contracts import EDGES, NODES, SUBTASKS, ContractError


def nodes_rows():
    return {
        "frame": [0, 0, 1], "time": [0.0, 0.0, 1 / 15], "node": ["hand", "cup", "cup"],
        "label": ["hand", "cup", "cup"], "role": ["hand", "receptacle", "receptacle"],
        "level": [0, 1, 1], "parent": [None, None, None],
        "pos_world": np.array([[0.1, 0.2, 0.3], [0.0, 0.0, 0.05], [0.0, 0.0, 0.05]]),
        "quat_world": np.array([[1.0, 0, 0, 0], [np.cos(0.3), 0, 0, np.sin(0.3)], [1.0, 0, 0, 0]]),
        "receptacle": [None, "cup", "cup"],
        "pos_receptacle": [None, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
        "quat_receptacle": [None, [1.0, 0, 0, 0], [1.0, 0, 0, 0]],
        "scale": np.array([[0.1, 0.05, 0.02], [0.08, 0.08, 0.1], [0.08, 0.08, 0.1]]),
    }


def edges_rows():
    return [{"frame": 3, "time": 0.2, "src": "knife", "dst": "avocado", "relation": "contact",
             "contact": True, "min_distance": -0.001, "closest_src": [0.0, 0.0, 0.1],
             "closest_dst": [0.0, 0.0, 0.099],
             "contact_points": [[0.0, 0.0, 0.099], [0.001, 0.0, 0.099]]},
            {"frame": 3, "time": 0.2, "src": "avocado", "dst": "board", "relation": "contact",
             "contact": False, "min_distance": 0.02}]


def test_nodes_round_trip(tmp_path):
    path = NODES.write(nodes_rows(), tmp_path / "nodes.parquet")
    table = NODES.read(path)
    assert table.column("node").to_pylist() == ["hand", "cup", "cup"]
    np.testing.assert_allclose(np.array(table.column("pos_world").to_pylist()), nodes_rows()["pos_world"])
    assert table.column("size_nunocs").null_count == 3  # optional column left out: null
    meta = pq.read_schema(path).metadata
    assert meta[b"psag.table"] == b"nodes" and meta[b"psag.version"] == b"3"
    assert table.column("shape_index").null_count == 3  # no shape retrieved: null


def test_edges_force_columns_exist_and_are_null_until_grounding(tmp_path):
    table = EDGES.read(EDGES.write(edges_rows(), tmp_path / "edges.parquet"))
    assert {"force", "torque", "contact_points", "closest_src_nunocs"} <= set(table.column_names)
    assert table.column("force").null_count == 2 and table.column("torque").null_count == 2
    np.testing.assert_allclose(table.column("contact_points").to_pylist()[0],  # stored as float32
                               [[0.0, 0.0, 0.099], [0.001, 0.0, 0.099]], rtol=1e-6)
    grounded = table.set_column(table.schema.get_field_index("force"), "force",
                                pa.array([[1.0, 0.0, -2.0], None], type=EDGES.schema.field("force").type))
    back = EDGES.read(EDGES.write(grounded, tmp_path / "grounded.parquet"))
    assert back.column("force").to_pylist() == [[1.0, 0.0, -2.0], None]


def raw_nodes(tmp_path, mutate, metadata=None):
    """A nodes file written with plain pyarrow, broken by `mutate`, bypassing the contract's writer."""
    table = NODES.build(nodes_rows())
    table = mutate(table)
    if metadata is not None:
        table = table.replace_schema_metadata(metadata)
    path = tmp_path / "nodes.parquet"
    pq.write_table(table, path)
    return path


@pytest.mark.parametrize("mutate, metadata, message", [
    (lambda t: t.drop_columns(["scale"]), None, "missing column 'scale'"),
    (lambda t: t.set_column(0, "frame", pa.array([0.0, 0.0, 1.0])), None, "column 'frame' has type double"),
    (lambda t: t.append_column("colour", pa.array(["r", "g", "b"])), None, "unexpected column 'colour'"),
    (lambda t: t, {b"psag.table": b"nodes", b"psag.version": b"4"}, "schema version 4, this code reads version 3"),
    (lambda t: t, {b"psag.table": b"edges", b"psag.version": b"1"}, "holds table 'edges'"),
    (lambda t: t, {}, "holds table '<unlabelled>'"),
    (lambda t: t.set_column(4, pa.field("role", pa.string()), pa.array(["hand", "cup", None])),
     None, "column 'role' .* 1 null values"),
    (lambda t: t.set_column(4, "role", pa.array(["hand", "bowl", "receptacle"])), None,
     r"column 'role' has values \['bowl'\]"),
])
def test_broken_files_are_named_with_the_column(tmp_path, mutate, metadata, message):
    if metadata is None:
        metadata = NODES.schema.metadata
    path = raw_nodes(tmp_path, mutate, metadata)
    with pytest.raises(ContractError, match=message) as err:
        NODES.read(path)
    assert str(path) in str(err.value)


def test_non_unit_quaternion_is_refused_on_write(tmp_path):
    rows = nodes_rows()
    rows["quat_world"] = rows["quat_world"] * 2.0
    with pytest.raises(ContractError, match="'quat_world': 3 quaternions are not unit norm"):
        NODES.write(rows, tmp_path / "nodes.parquet")
    assert not (tmp_path / "nodes.parquet").exists()


def test_write_refuses_unknown_columns_and_bad_rows(tmp_path):
    rows = nodes_rows()
    rows["colour"] = ["r", "g", "b"]
    with pytest.raises(ContractError, match="column 'colour' is not in nodes v3"):
        NODES.write(rows, tmp_path / "n.parquet")
    bad = edges_rows()
    bad[0]["closest_src"] = [0.0, 1.0]  # a 2-vector where a 3-vector belongs
    with pytest.raises(ContractError, match="do not fit edges v2"):
        EDGES.write(bad, tmp_path / "e.parquet")


def test_subtasks_need_increasing_frames(tmp_path):
    ok = [{"subtask": 0, "start_frame": 0, "end_frame": 10, "t_start": 0.0, "t_end": 0.66,
           "label": "approach", "trigger": "start", "src": None, "dst": None},
          {"subtask": 1, "start_frame": 10, "end_frame": 30, "t_start": 0.66, "t_end": 2.0,
           "label": "cut", "trigger": "contact_made", "src": "knife", "dst": "cucumber"}]
    assert SUBTASKS.read(SUBTASKS.write(ok, tmp_path / "s.parquet")).num_rows == 2
    ok[1]["end_frame"] = 10
    with pytest.raises(ContractError, match="end_frame > start_frame"):
        SUBTASKS.write(ok, tmp_path / "s2.parquet")


def test_not_a_parquet_file(tmp_path):
    path = tmp_path / "nodes.parquet"
    path.write_text("not parquet")
    with pytest.raises(ContractError, match="not a Parquet file"):
        NODES.read(path)


def test_version_1_files_read_as_version_2_with_the_new_columns_null(tmp_path):
    from psag.contracts.psag_tables import NODES_V1, SUBTASKS_V1
    path = NODES_V1.write(nodes_rows(), tmp_path / "nodes_v1.parquet")
    table = NODES.read(path)
    assert table.schema.equals(NODES.schema, check_metadata=False)
    assert table.column("node").to_pylist() == ["hand", "cup", "cup"]
    assert all(table.column(c).null_count == 3 for c in ("shape_category", "shape_index", "shape_similarity"))
    sub = [{"subtask": 0, "start_frame": 0, "end_frame": 10, "t_start": 0.0, "t_end": 0.66,
            "label": "approach", "trigger": "start", "src": None, "dst": None}]
    back = SUBTASKS.read(SUBTASKS_V1.write(sub, tmp_path / "sub_v1.parquet")).to_pylist()
    assert back[0]["goal_frame"] is None and back[0]["goal_contacts"] is None and back[0]["end_frame"] == 10
    # a broken v1 file is still named with its column
    broken = NODES_V1.build(nodes_rows()).drop_columns(["scale"]).replace_schema_metadata(NODES_V1.schema.metadata)
    pq.write_table(broken, tmp_path / "broken_v1.parquet")
    with pytest.raises(ContractError, match=r"missing column 'scale' \(nodes v1\)"):
        NODES.read(tmp_path / "broken_v1.parquet")


def test_version_2_files_read_as_version_3_and_edges_v1_as_v2(tmp_path):
    from psag.contracts.psag_tables import EDGES_V1, NODES_V2, SUBTASKS_V2
    table = NODES.read(NODES_V2.write(nodes_rows(), tmp_path / "nodes_v2.parquet"))
    assert table.schema.equals(NODES.schema, check_metadata=False)
    assert all(table.column(c).null_count == 3 for c in ("pose_frame", "material", "mass_kg", "nunocs_extent", "points"))
    edges = EDGES.read(EDGES_V1.write(edges_rows(), tmp_path / "edges_v1.parquet"))
    assert edges.column("contact_weights").null_count == len(edges)
    sub = [{"subtask": 0, "start_frame": 0, "end_frame": 10, "t_start": 0.0, "t_end": 0.66, "label": "cut",
            "trigger": "split", "src": "cucumber", "dst": "cucumber.1", "goal_frame": 10, "goal_contacts": []}]
    back = SUBTASKS.read(SUBTASKS_V2.write(sub, tmp_path / "sub_v2.parquet")).to_pylist()
    assert back[0]["expected_pieces"] is None and back[0]["goal_frame"] == 10


def test_a_pose_frame_outside_the_vocabulary_is_refused(tmp_path):
    rows = nodes_rows()
    rows["pose_frame"] = ["table", "table", "somewhere"]
    with pytest.raises(ContractError, match="column 'pose_frame' has values \\['somewhere'\\]"):
        NODES.write(rows, tmp_path / "n.parquet")


def test_subtask_goals_round_trip(tmp_path):
    rows = [{"subtask": 0, "start_frame": 0, "end_frame": 10, "t_start": 0.0, "t_end": 0.66, "label": "approach",
             "trigger": "start", "src": None, "dst": None, "goal_frame": 10, "goal_contacts": [["hand", "knife"]]}]
    back = SUBTASKS.read(SUBTASKS.write(rows, tmp_path / "s.parquet")).to_pylist()
    assert back[0]["goal_contacts"] == [["hand", "knife"]] and back[0]["goal_frame"] == 10
    rows[0]["goal_contacts"] = [["hand", "knife", "cup"]]              # a goal relation is a pair
    with pytest.raises(ContractError, match="do not fit subtasks v3"):
        SUBTASKS.write(rows, tmp_path / "s2.parquet")
