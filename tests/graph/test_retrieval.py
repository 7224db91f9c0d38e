"""Retrieval: the category is the detector's, the shape the nearest of that category; a label the
library lacks searches the whole library."""
import numpy as np
import torch

from psag.graph.retrieval import Retriever
from psag.shapes.encoder import PointNet2Encoder
from psag.shapes.library import CATEGORIES
from psag.shapes.train import embed_clouds
from tests.graph.scenes import box_points

SHAPES = [("board", box_points((-0.1, -0.08, -0.015), (0.1, 0.08, 0.0))),        # flat slab
          ("board", box_points((-0.07, -0.025, -0.03), (0.07, 0.025, 0.0))),      # a thick, narrow block
          ("cucumber", box_points((-0.06, -0.02, -0.02), (0.06, 0.02, 0.02))),
          ("knife", box_points((-0.01, -0.002, 0.0), (0.01, 0.002, 0.03), 0.002))]


def _retriever() -> Retriever:
    torch.manual_seed(0)
    model = PointNet2Encoder(16, len(CATEGORIES)).eval()
    emb = embed_clouds(model, [p for _, p in SHAPES], 128)
    rng = np.random.default_rng(0)
    points = np.stack([p[rng.choice(len(p), 512, replace=len(p) < 512)] for _, p in SHAPES])
    return Retriever(model, points, [c for c, _ in SHAPES], emb, 128)


def _seen(points: np.ndarray) -> list[np.ndarray]:
    """Two views of the shape moved on the table (embedding is pose invariant; each sees a part)."""
    c, s = np.cos(0.7), np.sin(0.7)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    moved = points @ R.T + [0.3, -0.1, 0.02]
    return [moved[moved[:, 0] < np.quantile(moved[:, 0], 0.8)], moved[moved[:, 1] > np.quantile(moved[:, 1], 0.2)]]


def test_the_detected_category_restricts_retrieval_to_its_nearest_shape():
    r = _retriever()
    clouds = _seen(SHAPES[2][1])                    # a cucumber-like block ...
    free = r.retrieve(clouds)
    assert free.category == "cucumber" and not free.restricted
    told = r.retrieve(clouds, "board")              # ... that the detector calls a board
    assert told.category == "board" and told.restricted
    assert told.index == 1                          # the board shaped like it (the block), not the slab
    assert told.similarity <= free.similarity
    np.testing.assert_array_equal(told.points, r.points[told.index])


def test_a_label_the_library_lacks_searches_the_whole_library():
    r = _retriever()
    clouds = _seen(SHAPES[0][1])
    free = r.retrieve(clouds)
    for label in ("spatula", None, ""):
        got = r.retrieve(clouds, label)
        assert not got.restricted
        assert (got.index, got.category, got.similarity) == (free.index, free.category, free.similarity)
