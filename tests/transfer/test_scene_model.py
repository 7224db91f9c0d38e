"""Segmentation of a fused cloud: table plane out, objects clustered, a support split from what stands on it."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from psag.transfer.evaluate import orientation_error_deg
from psag.transfer.scene_model import SegmentConfig, segment


def _box_surface(rng, lo, hi, n):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    p = rng.uniform(lo, hi, (n, 3))
    axis = rng.integers(0, 3, n)
    side = rng.integers(0, 2, n)
    p[np.arange(n), axis] = np.where(side, hi[axis], lo[axis])
    return p


def _scene(rng):
    table = np.c_[rng.uniform([0.05, -0.35], [0.95, 0.35], (20000, 2)), np.zeros(20000)]
    board = _box_surface(rng, [0.35, -0.1, 0.0], [0.65, 0.1, 0.015], 8000)
    board = board[board[:, 2] > 0.0]                     # its underside lies on the table
    d = rng.normal(size=(4000, 3))
    ball = 0.03 * d / np.linalg.norm(d, axis=1, keepdims=True) + [0.5, 0.0, 0.045]
    ball = ball[ball[:, 2] > 0.016]
    can = _box_surface(rng, [0.75, 0.15, 0.0], [0.81, 0.21, 0.1], 8000)
    can = can[can[:, 2] > 0.0]
    parts = [table, board, ball, can]
    return [p + rng.normal(0, 0.0007, p.shape) for p in parts]


def test_segment_separates_table_support_and_objects():
    rng = np.random.default_rng(0)
    table, board, ball, can = _scene(rng)
    cloud = np.concatenate([table, board, ball, can])
    plane, clusters = segment(cloud, SegmentConfig(voxel_m=0.003))
    assert abs(plane[2]) > 0.999 and abs(plane[3]) < 0.001
    assert len(clusters) == 3
    centres = {k: np.mean(v, 0) for k, v in (("board", board), ("ball", ball), ("can", can))}
    for name, c in centres.items():
        got = min(clusters, key=lambda k: np.linalg.norm(k.mean(0) - c))
        assert np.linalg.norm(got.mean(0) - c) < 0.01, name
    # the can's foot (below the table clearance) is given back: it spans from near the table to its top
    can_c = min(clusters, key=lambda k: np.linalg.norm(k.mean(0) - centres["can"]))
    assert can_c[:, 2].min() < 0.006 and can_c[:, 2].max() > 0.095


def test_orientation_error_honours_box_symmetries():
    A = np.eye(3)
    R = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    # a body round about z (equal x, y extents): turning about z is no error, tilting is
    assert orientation_error_deg(R @ A, A, np.array([0.1, 0.1, 0.05]), 0.12) < 1e-9
    tilt = Rotation.from_euler("x", 7, degrees=True).as_matrix()
    assert abs(orientation_error_deg(tilt @ A, A, np.array([0.1, 0.1, 0.05]), 0.12) - 7) < 1e-9
    # a box with three distinct extents: axis signs are free, a turn about z counts
    flip = np.diag([-1.0, -1.0, 1.0])
    assert orientation_error_deg(A @ flip, A, np.array([0.3, 0.2, 0.02]), 0.12) < 1e-9
    assert abs(orientation_error_deg(R @ A, A, np.array([0.3, 0.2, 0.02]), 0.12) - 30) < 1e-6
    # round in all three: no orientation
    assert orientation_error_deg(R, A, np.array([0.07, 0.07, 0.068]), 0.12) is None


def test_retrieval_among_prompted_categories_is_retrieval_from_their_shapes_alone():
    from psag.graph.retrieval import Retriever
    from tests.graph.retriever import exact_retriever

    r = exact_retriever()                                   # board, cucumber, knife
    cucumber = r.points[r.categories.index("cucumber")]
    assert r.retrieve([cucumber]).category == "cucumber"
    keep = [i for i, c in enumerate(r.categories) if c in ("board", "knife")]
    alone = Retriever(r.model, r.points[keep], [r.categories[i] for i in keep], r.embeddings[keep], r.n_points)
    got, want = r.retrieve([cucumber], categories=["board", "knife", "table"]), alone.retrieve([cucumber])
    assert got.category == want.category and got.category != "cucumber"
    np.testing.assert_array_equal(got.points, want.points)
    assert got.similarity == pytest.approx(want.similarity, abs=1e-6)
    with pytest.raises(ValueError, match=r"none of the categories \['table'\] is in the shape library"):
        r.retrieve([cucumber], categories=["table"])


def test_a_cluster_takes_a_prompted_category_only():
    from psag.transfer.errors import TransferError
    from psag.transfer.scene_model import fit_object, prompted_categories
    from tests.graph.retriever import exact_retriever

    r = exact_retriever()
    assert prompted_categories("table. board. dough. cucumber.", r.categories) == ("board", "cucumber")
    assert prompted_categories("", r.categories) is None
    with pytest.raises(TransferError, match=r"prompt 'table\. dough\.' names no category of the shape library"):
        prompted_categories("table. dough.", r.categories)
    cluster = r.points[r.categories.index("cucumber")] + [0.5, 0.0, 0.03]
    cfg = SegmentConfig()
    assert fit_object(cluster, r, cfg).category == "cucumber"
    other = fit_object(cluster, r, cfg, categories=("board", "knife"))
    # the nearest of the prompted shapes, fitted as a rigid body (not the deformable cucumber's principal axes)
    assert other.category == r.retrieve([cluster], categories=("board", "knife")).category and not other.deformable
