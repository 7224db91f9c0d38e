"""Near-copies: no library shape may be a copy of an object the pipeline is shown or tested on.

A library shape is a near-copy of a scene object of its category when their Chamfer distance (both in
the category frame) is below max(min_corpus_chamfer_m, 1.25 x the object's noise floor), the floor
being the Chamfer distance between two samplings of the object's own mesh at the library's density:
that close, the shape could be that object.

Two uses. The shapes stage refuses draws that are near-copies of the objects of the repository's scene
specs (psag/corpus/scenes, the demonstrations' and the test scenes', built with NOMINAL_SEED): files,
as for the vision helper, never the corpus's entries, so a video's key never retrains the encoder.
The stages that retrieve from the library check the objects of their item as they are really built
(the graph stage a corpus video's, with its seed; transfer and execute a test scene's, with
transfer.seed) and fail that item naming the shape and the object: what the library could not know
(another seed, a scene spec of a user's) is caught there. Those items' keys hold the library and the
scene, so the check reruns with them. It reads scene specs, ground truth: as evaluation does, its
result is pass or fail, never an input of an estimate.
"""
from __future__ import annotations

import json
import pathlib
from dataclasses import dataclass
from typing import Callable

import numpy as np

from psag.corpus.scene import SCENES_DIR, build_objects, load_spec
from psag.shapes.library import CATEGORIES, chamfer, sample_surface
from psag.stage import StageError

FLOOR_FACTOR = 1.25      # an object within 1.25 sampling floors of a shape could be that shape
NOMINAL_SEED = 0         # the seed the library's reference objects are built with (the shipped videos' and transfer.seed)


class NearCopyError(StageError):
    """A library shape is a near-copy of a scene object; the message names both."""


@dataclass(frozen=True)
class SceneObject:
    where: str                    # "corpus video rolling_dough" / "test scene cutting_avocado_large"
    name: str
    category: str
    points: np.ndarray            # (n,3) surface samples, category frame
    floor: float                  # Chamfer distance of two samplings of its mesh, m


@dataclass(frozen=True)
class NearCopy:
    shape: str                    # "board seed 7923 (library index 41)"
    obj: SceneObject
    distance: float
    limit: float

    def __str__(self) -> str:
        return (f"library shape {self.shape} is a near-copy of {self.obj.where}'s object {self.obj.name!r} "
                f"(Chamfer {self.distance * 1e3:.2f} mm < {self.limit * 1e3:.2f} mm)")


def scene_objects(spec, seed: int, n_points: int, where: str) -> list[SceneObject]:
    """The objects of a scene spec built with `seed` (psag.corpus.scene.build_objects), of the library's categories."""
    geometry = build_objects(spec, seed)
    out = []
    for o in spec.objects:
        if o.name in geometry and o.kind in CATEGORIES:
            a = sample_surface(geometry[o.name].mesh, n_points, 0)[0]
            b = sample_surface(geometry[o.name].mesh, n_points, 1)[0]
            out.append(SceneObject(where, o.name, o.kind, a, chamfer(a, b)))
    return out


def near_copies(points: np.ndarray, categories, seeds, objects: list[SceneObject], min_chamfer: float) -> list[NearCopy]:
    """Every (library shape, scene object) pair of one category closer than the object's limit."""
    out = []
    for i, (pts, cat, seed) in enumerate(zip(points, categories, seeds)):
        for o in objects:
            if o.category != cat:
                continue
            limit = max(min_chamfer, FLOOR_FACTOR * o.floor)
            d = chamfer(np.asarray(pts, float), o.points)
            if d < limit:
                out.append(NearCopy(f"{cat} seed {int(seed)} (library index {i})", o, d, limit))
    return out


def is_near_copy(shape, objects: list[SceneObject], min_chamfer: float) -> bool:
    """Whether a library draw (psag.shapes.library.Shape) is a near-copy of one of `objects`."""
    return bool(near_copies(shape.points[None], [shape.category], [shape.seed], objects, min_chamfer))


def closest(points: np.ndarray, categories, objects: list[SceneObject]) -> dict[str, float]:
    """Per category of `objects`, the smallest Chamfer distance of a library shape to one of them, m."""
    out: dict[str, float] = {}
    for pts, cat in zip(points, categories):
        for o in objects:
            if o.category == cat:
                out[cat] = min(out.get(cat, float("inf")), chamfer(np.asarray(pts, float), o.points))
    return out


def spec_objects(spec_paths, n_points: int) -> list[SceneObject]:
    """The objects of the scene specs `spec_paths` (name -> file) as NOMINAL_SEED builds them."""
    out = []
    for name, path in sorted(spec_paths.items()):
        out += scene_objects(load_spec(str(path), name), NOMINAL_SEED, n_points, f"scene spec {name}")
    return out


def reference_specs() -> dict[str, pathlib.Path]:
    """The repository's scene specs, by name: the demonstrations' (scene:<name>) and the test scenes' (test:<name>)."""
    specs = {f"scene:{p.stem}": p for p in sorted(SCENES_DIR.glob("*.yaml"))}
    specs.update({f"test:{p.stem}": p for p in sorted((SCENES_DIR / "test").glob("*.yaml"))})
    return specs


def check_library(shapes_dir, objects_of: Callable[[int], list[SceneObject]]) -> None:
    """Raise NearCopyError naming every library shape of shapes_dir that is a near-copy of one of the objects
    `objects_of` gives for the library's surface samples per shape (the density their floors are taken at)."""
    shapes_dir = pathlib.Path(shapes_dir)
    with np.load(shapes_dir / "library.npz") as lib:
        if "min_corpus_chamfer_m" not in lib:
            raise StageError(f"shape library {shapes_dir}: library.npz has no min_corpus_chamfer_m (written before "
                             "the near-copy check); run the shapes stage again")
        points, categories, seeds = lib["points"], [str(c) for c in lib["categories"]], lib["seeds"]
        min_chamfer = float(lib["min_corpus_chamfer_m"])
    found = near_copies(points, categories, seeds, objects_of(points.shape[1]), min_chamfer)
    if found:
        raise NearCopyError(f"shape library {shapes_dir}: " + "; ".join(map(str, found)) +
                            ". The library must not hold the objects it is evaluated on: change shapes.library.seed "
                            "(or the scene's seed) and run the shapes stage again")


def check_corpus_video(shapes_dir, corpus_dir, video: str) -> None:
    """The near-copy check of a corpus video's objects (psag.shapes.novelty)."""
    check_library(shapes_dir, lambda n: corpus_video_objects(corpus_dir, video, n))


def check_test_scene(shapes_dir, scene: str, seed: int) -> None:
    """The near-copy check of a test scene's objects, built with `seed` (transfer.seed)."""
    check_library(shapes_dir, lambda n: scene_objects(load_spec(f"test/{scene}", scene), seed, n, f"test scene {scene}"))


def corpus_video_objects(corpus_dir, video: str, n_points: int) -> list[SceneObject]:
    """The objects of a corpus video, from the scene and seed its meta.json records; none for a user's video
    (no scene spec: nothing the library could have copied). A spec changed since the video was rendered is an error."""
    meta = json.loads((pathlib.Path(corpus_dir) / "meta.json").read_text())
    p = meta.get("params", {})
    if "scene_digest" not in p:
        return []
    spec = load_spec(p["video"]["scene"], video)
    if spec.digest != p["scene_digest"]:
        raise StageError(f"corpus video {video!r}: its scene spec {spec.source} changed since the video was rendered; "
                         "run the corpus stage again")
    return scene_objects(spec, int(p["video"]["seed"]), n_points, f"corpus video {video}")
