"""A real retriever over a small library of exactly known shapes (an encoder with seeded weights)."""
from __future__ import annotations

import numpy as np
import torch

from psag.graph.retrieval import Retriever
from psag.shapes.encoder import PointNet2Encoder
from psag.shapes.library import CATEGORIES
from psag.shapes.train import embed_clouds
from tests.graph.scenes import box_points


def exact_retriever(shapes: dict[str, np.ndarray] | None = None) -> Retriever:
    torch.manual_seed(0)
    shapes = shapes or {"knife": box_points((-0.01, -0.002, 0.0), (0.01, 0.002, 0.03), 0.002),
                        "cucumber": box_points((-0.06, -0.02, -0.02), (0.06, 0.02, 0.02)),
                        "board": box_points((-0.1, -0.08, -0.015), (0.1, 0.08, 0.0))}
    model = PointNet2Encoder(16, len(CATEGORIES)).eval()
    cats = sorted(shapes)
    emb = embed_clouds(model, [shapes[c] for c in cats], 128)
    return Retriever(model, np.stack([_resample(shapes[c], 512) for c in cats]), cats, emb, 128)


def _resample(p: np.ndarray, n: int) -> np.ndarray:
    return p[np.random.default_rng(0).choice(len(p), n, replace=len(p) < n)]
