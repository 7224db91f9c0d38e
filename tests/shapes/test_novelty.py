"""The near-copy check where the library is used: a library holding a scene object's shape fails,
naming both; one far from every object passes; the shipped libraries (ci, default) hold no near-copy
of any corpus video or test scene as those are really built; and the library's key holds no corpus entry."""
import json
import pathlib

import numpy as np
import pytest
import yaml

from psag.config import load_config
from psag.corpus.config import CorpusConfig
from psag.corpus.scene import build_objects, load_spec
from psag.shapes.config import ShapesConfig
from psag.shapes.library import CATEGORIES, generate, make_shape, sample_surface
from psag.shapes.novelty import (NearCopyError, check_corpus_video, check_test_scene, is_near_copy, near_copies,
                                 reference_specs, scene_objects, spec_objects)
from psag.stage import StageError, Workspace
from psag.transfer.config import TEST_SCENES, TransferConfig

ROOT = pathlib.Path(__file__).resolve().parents[2]
PARAMS = ROOT / "params.yaml"


def _library(folder: pathlib.Path, shapes: list[tuple[str, int, np.ndarray]], min_chamfer: float = 0.001) -> pathlib.Path:
    """library.npz as the shapes stage writes it (the fields the check reads)."""
    folder.mkdir(parents=True)
    np.savez_compressed(folder / "library.npz", points=np.stack([p for _, _, p in shapes]).astype(np.float32),
                        categories=np.array([c for c, _, _ in shapes]), seeds=np.array([s for _, s, _ in shapes]),
                        min_corpus_chamfer_m=np.float64(min_chamfer))
    return folder


def _corpus_video(folder: pathlib.Path, scene: str, seed: int, digest: str | None = None) -> pathlib.Path:
    folder.mkdir(parents=True)
    params = {"video": {"scene": scene, "seconds": 1.0, "seed": seed},
              "scene_digest": digest or load_spec(scene, folder.name).digest}
    (folder / "meta.json").write_text(json.dumps({"video": folder.name, "params": params}))
    return folder


def _surface(scene: str, obj: str, seed: int, sampling: int) -> np.ndarray:
    """Another sampling of a scene object's own mesh: the object itself, as a library would hold a copy."""
    spec = load_spec(scene, scene)
    return sample_surface(build_objects(spec, seed)[obj].mesh, 1024, sampling)[0]


def test_a_library_holding_a_corpus_object_fails_naming_the_shape_and_the_object(tmp_path):
    board = _surface("rolling_dough", "board", 0, 7)
    pin = _surface("rolling_dough", "rolling_pin", 0, 7)
    lib = _library(tmp_path / "lib", [("board", 11, board), ("board", 12, 2.0 * board), ("rolling_pin", 13, 2.0 * pin)])
    video = _corpus_video(tmp_path / "corpus" / "rolling_dough", "rolling_dough", 0)
    with pytest.raises(NearCopyError) as err:
        check_corpus_video(lib, video, "rolling_dough")
    msg = str(err.value)
    assert "library shape board seed 11 (library index 0)" in msg
    assert "corpus video rolling_dough's object 'board'" in msg
    assert "seed 12" not in msg and "seed 13" not in msg        # twice the size: no copy
    far = _library(tmp_path / "far", [("board", 12, 2.0 * board), ("rolling_pin", 13, 2.0 * pin)])
    check_corpus_video(far, video, "rolling_dough")


def test_a_test_scene_object_in_the_library_fails_the_test_scene(tmp_path):
    dough = _surface("test/rolling_dough_large", "dough", 0, 3)
    lib = _library(tmp_path / "lib", [("dough", 5, dough)])
    with pytest.raises(NearCopyError, match="test scene rolling_dough_large's object 'dough'"):
        check_test_scene(lib, "rolling_dough_large", 0)
    check_test_scene(lib, "cutting_avocado_firm", 0)             # no dough there


def test_a_users_video_has_nothing_to_check_and_a_changed_spec_is_named(tmp_path):
    board = _surface("rolling_dough", "board", 0, 7)
    lib = _library(tmp_path / "lib", [("board", 11, board)])
    user = tmp_path / "corpus" / "mine"
    user.mkdir(parents=True)
    (user / "meta.json").write_text(json.dumps({"video": "mine", "source": "user", "ground_truth": False}))
    check_corpus_video(lib, user, "mine")
    stale = _corpus_video(tmp_path / "corpus" / "rolling_dough", "rolling_dough", 0, digest="0" * 64)
    with pytest.raises(StageError, match="rolling_dough.*changed since the video was rendered"):
        check_corpus_video(lib, stale, "rolling_dough")
    old = tmp_path / "old"
    old.mkdir()
    np.savez_compressed(old / "library.npz", points=board[None], categories=np.array(["board"]), seeds=np.array([1]))
    with pytest.raises(StageError, match="no min_corpus_chamfer_m"):
        check_corpus_video(old, _corpus_video(tmp_path / "c2" / "rolling_dough", "rolling_dough", 0), "rolling_dough")


def test_the_limit_is_the_larger_of_min_chamfer_and_the_objects_floor():
    objs = scene_objects(load_spec("rolling_dough", "rolling_dough"), 0, 256, "corpus video rolling_dough")
    shapes = [make_shape(c, 3, 256) for c in ("board", "cup", "knife")]
    pts, cats, seeds = np.stack([s.points for s in shapes]), [s.category for s in shapes], [3, 3, 3]
    # 1 m: every shape is a copy of every object of its category; no knife in the scene, no cross-category pair
    found = near_copies(pts, cats, seeds, objs, 1.0)
    want = {(s.category, o.name) for s in shapes for o in objs if o.category == s.category}
    assert {(f.shape.split()[0], f.obj.name) for f in found} == want == {("board", "board"), ("cup", "bowl_cup")}
    assert all(f.limit == 1.0 for f in found)
    tight = near_copies(pts, cats, seeds, objs, 0.0)              # the floors alone
    assert all(f.limit == pytest.approx(1.25 * f.obj.floor) for f in tight)


def _seen_objects(profile: str, n_points: int):
    """Every object the pipeline shows the library in `profile`: each corpus video's with its own seed, each
    test scene's with transfer.seed."""
    videos = load_config("corpus", CorpusConfig, PARAMS, profile).videos
    seed = load_config("transfer", TransferConfig, PARAMS, profile).seed
    objs = []
    for v, c in videos.items():
        objs += scene_objects(load_spec(c.scene, v), c.seed, n_points, f"corpus video {v}")
    for s in TEST_SCENES:
        objs += scene_objects(load_spec(f"test/{s}", s), seed, n_points, f"test scene {s}")
    return objs


@pytest.mark.parametrize("profile", ["ci", "default"])
def test_the_shipped_library_holds_no_near_copy_of_a_corpus_video_or_test_scene(profile):
    lib = load_config("shapes", ShapesConfig, PARAMS, profile).library
    refs = spec_objects(reference_specs(), lib.surface_points)
    shapes = generate(lib.per_category, lib.seed, lib.surface_points,
                      lambda s: is_near_copy(s, refs, lib.min_corpus_chamfer_m))
    assert len(shapes) == lib.per_category * len(CATEGORIES)
    found = near_copies(np.stack([s.points for s in shapes]), [s.category for s in shapes], [s.seed for s in shapes],
                        _seen_objects(profile, lib.surface_points), lib.min_corpus_chamfer_m)
    assert not found, "\n".join(map(str, found))


def test_the_library_key_holds_no_corpus_entry(tmp_path):
    from psag import stages
    params = yaml.safe_load(PARAMS.read_text())
    params["corpus"]["videos"]["rolling_dough"]["seed"] = 5
    del params["corpus"]["videos"]["slicing_pizza"]
    changed = tmp_path / "params.yaml"
    changed.write_text(yaml.safe_dump(params))
    stage = stages.get("shapes")
    keys = []
    for path in (PARAMS, changed):
        ws = Workspace(tmp_path, path, "ci")
        keys.append([(i.params, dict(i.inputs)) for i in stage.items(ws.config("shapes", ShapesConfig), ws)])
    assert keys[0] == keys[1]
    tasks = ("cutting_avocado", "cutting_vegetable", "pouring_liquid", "rolling_dough", "slicing_pizza")
    assert set(keys[0][0][1]) == {f"scene:{t}" for t in tasks} | {f"test:{s}" for s in TEST_SCENES}


def test_dvc_lists_what_the_shapes_stage_reads(tmp_path):
    """Every file the library's item hashes lies under one of the dvc stage's deps, and its params deps are
    the shapes section's (and the profile's) alone: no corpus entry."""
    from psag import stages
    spec = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]["shapes"]
    ws = Workspace(tmp_path, PARAMS, "ci")
    item, = stages.get("shapes").items(ws.config("shapes", ShapesConfig), ws)
    deps = [ROOT / d for d in spec["deps"]]
    assert all(any(pathlib.Path(p).is_relative_to(d) for d in deps) for p in item.inputs.values())
    assert set(spec["params"]) == {"profile", "shapes"} | {f"profiles.{p}.shapes" for p in ("ci", "default", "paper")}
