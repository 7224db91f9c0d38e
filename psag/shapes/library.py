"""The procedural shape library: seeded instances of every object category of the five tasks.

Each instance is built by the corpus's kind builders (psag.corpus.objects) from size parameters
drawn around the builder's defaults (each size factor in [0.7, 1.4]) with library seeds, so a
library shape has the category's canonical frame (the knife's edge centre, the cup's axis, ...)
but never the geometry of an object of the repository's scene specs: a draw that is a near-copy of
one (psag.shapes.novelty) is refused. Which videos the corpus renders, and their seeds, are no input:
the stages that use the library check the objects they see against it.
Deformable categories (material in the corpus) are marked: their pose follows the points.
"""
from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Callable

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

from psag.corpus.objects import KINDS, build

CATEGORIES = ("knife", "avocado", "cup", "carton", "rolling_pin", "board", "pizza", "slicer", "cucumber",
              "tomato", "dough", "liquid", "banana", "pit", "apple", "mug", "bottle", "table")
DEFORMABLE = frozenset({"avocado", "pizza", "cucumber", "tomato", "dough", "liquid", "banana"})
_NOT_SIZES = {"color", "handle_color", "skin", "flesh", "crust", "sauce", "cheese", "level"}


@dataclass
class Shape:
    category: str
    seed: int
    size: dict                    # the builder's size parameters
    points: np.ndarray            # (n,3) surface samples, category frame
    normals: np.ndarray           # (n,3)

    @property
    def deformable(self) -> bool:
        return self.category in DEFORMABLE


def size_defaults(category: str) -> dict:
    sig = inspect.signature(KINDS[category])
    return {k: p.default for k, p in sig.parameters.items() if k != "rng" and k not in _NOT_SIZES}


def draw_size(category: str, rng: np.random.Generator) -> dict:
    """Size parameters around the builder's defaults, every length scaled by its own factor."""
    out = {}
    for k, v in size_defaults(category).items():
        if isinstance(v, tuple):
            out[k] = tuple(float(x) * rng.uniform(0.7, 1.4) for x in v)
        elif isinstance(v, (int, float)):
            out[k] = float(v) * rng.uniform(0.7, 1.4)
    if category == "knife":                         # keep the blade a blade
        out["thickness"] = min(out["thickness"], 0.3 * out["blade_height"])
    if category in ("cup", "carton"):
        lim = 0.3 * (out["radius"] if category == "cup" else min(out["half"][:2]))
        out["wall"] = min(out["wall"], lim)
    if category == "slicer":
        out["bevel"] = min(out["bevel"], 0.5 * out["radius"])
    return out


def sample_surface(mesh: o3d.geometry.TriangleMesh, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    o3d.utility.random.seed(int(seed))
    mesh.compute_vertex_normals()
    pcd = mesh.sample_points_uniformly(n, use_triangle_normal=True)
    return np.asarray(pcd.points).copy(), np.asarray(pcd.normals).copy()


def chamfer(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric Chamfer distance (mean of both one-sided mean nearest-neighbour distances), m."""
    return 0.5 * (float(cKDTree(b).query(a)[0].mean()) + float(cKDTree(a).query(b)[0].mean()))


def make_shape(category: str, seed: int, n_points: int) -> Shape:
    rng = np.random.default_rng([seed, CATEGORIES.index(category)])
    size = draw_size(category, rng)
    geom = build(category, size, rng)
    pts, nrm = sample_surface(geom.mesh, n_points, seed)
    return Shape(category, seed, size, pts, nrm)


def generate(per_category: int, seed: int, n_points: int, refused: Callable[[Shape], bool] = lambda s: False,
             progress=None) -> list[Shape]:
    """The library: `per_category` instances of every category, from seeds `seed`, `seed` + 1, ..., skipping
    every draw `refused` refuses (a near-copy of a scene object, psag.shapes.novelty)."""
    shapes = []
    for c in CATEGORIES:
        made, s = 0, seed
        while made < per_category:
            if s - seed > 20 * per_category:
                raise RuntimeError(f"shape library: category {c!r}: {s - seed} draws, all refused as near-copies")
            shape = make_shape(c, s, n_points)
            s += 1
            if refused(shape):
                continue
            shapes.append(shape)
            made += 1
            if progress is not None:
                progress()
    return shapes
