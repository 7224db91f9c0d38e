"""Metrics against ground truth: a graph scored against itself is perfect; a shifted one shows the shift."""
import json

import numpy as np

import pytest

from psag.contracts import EDGES, NODES
from psag.graph import metrics, tables
from psag.graph.build import build_graph
from psag.graph.config import GraphConfig
from tests.graph.retriever import exact_retriever
from tests.graph.scenes import cutting_scene, observation


def _corpus_of(g, tmp_path, shift=(0.0, 0.0, 0.0)):
    d = tmp_path / "corpus"
    rows = tables.node_rows(g)
    for r in rows:
        r["pos_world"] = [a + b for a, b in zip(r["pos_world"], shift)]
    NODES.write(rows, d / "nodes.parquet")
    EDGES.write(tables.edge_rows(g), d / "edges.parquet")
    roles = {"hand": ["right_hand"], "tool": ["knife"], "object": ["cucumber"], "other": ["board", "mug", "table"]}
    (d / "meta.json").write_text(json.dumps({"video": "handmade", "roles_for_evaluation_only": roles}))
    return d


@pytest.fixture(scope="module")
def graph():
    return build_graph(observation(cutting_scene()), GraphConfig(contact_threshold_m=0.005), exact_retriever(), progress=False)


def test_a_graph_against_itself_scores_perfectly(graph, tmp_path):
    d = _corpus_of(graph, tmp_path)
    NODES.write(tables.node_rows(graph), tmp_path / "n.parquet")
    EDGES.write(tables.edge_rows(graph), tmp_path / "e.parquet")
    m = metrics.evaluate(graph, tmp_path / "n.parquet", tmp_path / "e.parquet", d, 2)
    assert m["position_error_m"] == 0.0 and m["orientation_error_deg"] == 0.0
    assert m["contact_precision"] == 1.0 and m["contact_recall"] == 1.0
    assert m["subtask_boundaries"]["error_frames"] == 0.0
    assert m["distractors_kept_fraction"] == 0.0 and set(m["distractors"]["seen"]) == {"board", "mug", "table"}


def test_a_shifted_truth_shows_as_the_position_error(graph, tmp_path):
    d = _corpus_of(graph, tmp_path, shift=(0.003, -0.004, 0.0))
    NODES.write(tables.node_rows(graph), tmp_path / "n.parquet")
    EDGES.write(tables.edge_rows(graph), tmp_path / "e.parquet")
    m = metrics.evaluate(graph, tmp_path / "n.parquet", tmp_path / "e.parquet", d, 2)
    assert m["position_error_m"] == pytest.approx(0.005, abs=1e-5)


def test_orientation_error_ignores_the_box_sign_flips_only():
    import numpy as np
    from scipy.spatial.transform import Rotation
    R = Rotation.from_rotvec([0.3, 0.2, -0.1]).as_matrix()
    assert metrics.angle_deg(R, R @ np.diag([-1, -1, 1])) == pytest.approx(0.0, abs=1e-4)   # arccos near 1
    assert metrics.angle_deg(R, R @ Rotation.from_rotvec([0, 0, np.radians(10)]).as_matrix()) == pytest.approx(10.0, abs=1e-6)


def test_plane_alignment_undoes_a_turn_about_z_and_a_shift_in_the_plane():
    from scipy.spatial.transform import Rotation
    from psag.graph.metrics import plane_alignment
    W_true = np.eye(4)
    W_true[:3, :3] = Rotation.from_euler("xz", [-120, 30], degrees=True).as_matrix()
    W_true[:3, 3] = [0.1, -0.5, 0.45]
    M = np.eye(4)                                              # the estimate's world: turned 70 deg, shifted
    M[:3, :3] = Rotation.from_euler("z", 70, degrees=True).as_matrix()
    M[:3, 3] = [0.3, 0.2, 0.0]
    W_est = M @ W_true
    np.testing.assert_allclose(plane_alignment(W_est, W_true) @ W_est, W_true, atol=1e-9)
    # a wrong height is not hidden: only the turn about z and the shift in xy are undone
    W_high = W_est.copy()
    W_high[2, 3] += 0.05
    assert (plane_alignment(W_high, W_true) @ W_high)[2, 3] == pytest.approx(0.5)
