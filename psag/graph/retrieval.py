"""Shape retrieval: the library shape whose learned embedding is nearest to an object's observed clouds.

The category comes from the detection, the shape from retrieval (the paper detects with a text
prompt and retrieves a model for that object): given the detector's label, the nearest shape is
sought among the library's shapes of that category; a label the library lacks (a user's own
category) searches the whole library. A robot cell's clusters carry no label: they are sought among
the categories the cell's prompt names.
A library shape built by a kind builder with a handle (psag.corpus.objects: `Geometry.grasp`) comes
back with its grasp point in its category frame, rebuilt from the library's size parameters: what
the model says about where a hand holds it (the knife's handle end), not what the video shows.
"""
from __future__ import annotations

import json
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
    restricted: bool = False      # sought among the shapes of the detected category only
    grasp: np.ndarray | None = None   # (3,) where a hand holds the shape (its builder's handle), category frame

    @property
    def deformable(self) -> bool:
        return self.category in DEFORMABLE


class Retriever:
    """Embeds observed clouds with the trained encoder and looks up the nearest library embedding."""

    def __init__(self, model, library_points: np.ndarray, categories: list[str], embeddings: np.ndarray, n_points: int,
                 sizes: list[dict] | None = None):
        self.model, self.points, self.categories = model, library_points, categories
        self.embeddings, self.n_points = embeddings, n_points
        self.sizes = sizes        # each shape's builder size parameters (grasp points), None if unknown

    @classmethod
    def load(cls, shapes_dir) -> "Retriever":
        import pathlib
        from psag.shapes.train import load
        model, points, categories, embeddings, n_points = load(shapes_dir)
        lib = np.load(pathlib.Path(shapes_dir) / "library.npz")
        sizes = [json.loads(str(x)) for x in lib["sizes"]] if "sizes" in lib.files else None
        return cls(model, points, categories, embeddings, n_points, sizes)

    def grasp(self, index: int) -> np.ndarray | None:
        """The grasp point of library shape `index` (category frame), None for a shape without a handle."""
        if self.sizes is None or index >= len(self.sizes):
            return None
        from psag.corpus.objects import KINDS, build
        if self.categories[index] not in KINDS:
            return None
        g = build(self.categories[index], self.sizes[index], np.random.default_rng(0)).grasp
        return None if g is None else np.asarray(g[0], float)

    def retrieve(self, clouds: list[np.ndarray], category: str | None = None,
                 categories: Iterable[str] | None = None) -> Retrieved:
        """The nearest library shape to the clouds' mean embedding.

        category: the detected label; the search is among its shapes where the library has that
        category, else among all (Retrieved.restricted says which). categories: a prompt's
        categories; the search is among their shapes only, and none of them in the library is an error."""
        from psag.shapes.train import embed_clouds
        z = embed_clouds(self.model, clouds, self.n_points).mean(0)
        sims = self.embeddings @ (z / np.linalg.norm(z))
        names = np.asarray(self.categories)
        if categories is not None:
            allowed = sorted(set(categories))
            pool = np.flatnonzero(np.isin(names, allowed))
            if not len(pool):
                raise ValueError(f"retrieval: none of the categories {allowed} is in the shape library "
                                 f"({sorted(set(self.categories))})")
            restricted = True
        else:
            pool = np.flatnonzero(names == category) if category else np.empty(0, int)
            restricted = len(pool) > 0
            if not restricted:
                pool = np.arange(len(sims))
        i = int(pool[np.argmax(sims[pool])])
        return Retrieved(i, self.categories[i], self.points[i], float(sims[i]), restricted, self.grasp(i))
