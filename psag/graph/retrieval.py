"""Shape retrieval: the library shape whose learned embedding is nearest to an object's observed clouds,
among the whole library or among the shapes of the categories a prompt names."""
from __future__ import annotations

from collections.abc import Iterable

from dataclasses import dataclass

import numpy as np

from psag.shapes.library import DEFORMABLE


@dataclass
class Retrieved:
    index: int
    category: str
    points: np.ndarray            # library shape, category frame
    similarity: float

    @property
    def deformable(self) -> bool:
        return self.category in DEFORMABLE


class Retriever:
    """Embeds observed clouds with the trained encoder and looks up the nearest library embedding."""

    def __init__(self, model, library_points: np.ndarray, categories: list[str], embeddings: np.ndarray, n_points: int):
        self.model, self.points, self.categories = model, library_points, categories
        self.embeddings, self.n_points = embeddings, n_points

    @classmethod
    def load(cls, shapes_dir) -> "Retriever":
        from psag.shapes.train import load
        return cls(*load(shapes_dir))

    def retrieve(self, clouds: list[np.ndarray], categories: Iterable[str] | None = None) -> Retrieved:
        """The nearest library shape; `categories`: only among the shapes of these categories."""
        from psag.shapes.train import embed_clouds
        z = embed_clouds(self.model, clouds, self.n_points).mean(0)
        sims = self.embeddings @ (z / np.linalg.norm(z))
        if categories is not None:
            allowed = set(categories)
            keep = np.array([c in allowed for c in self.categories])
            if not keep.any():
                raise ValueError(f"retrieval: none of the categories {sorted(allowed)} is in the shape library "
                                 f"({sorted(set(self.categories))})")
            sims = np.where(keep, sims, -np.inf)
        i = int(np.argmax(sims))
        return Retrieved(i, self.categories[i], self.points[i], float(sims[i]))
