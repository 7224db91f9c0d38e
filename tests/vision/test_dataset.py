"""The training set: a pure function of its seeds, disjoint from the corpus scenes, labelled consistently."""
import numpy as np
import pytest

from psag.corpus.scene import SCENES_DIR, load_spec
from psag.vision import dataset
from psag.vision.config import DatasetConfig
from psag.vision.layout import Layout, Thing, View, draw_layout, near_copy
from psag.vision.nets import CATEGORIES

CFG = DatasetConfig(scenes=2, val_scenes=1, views=2, width=48, height=36, supersample=1)
CORPUS = {p.stem: load_spec(str(p)) for p in sorted(SCENES_DIR.glob("*.yaml")) + sorted((SCENES_DIR / "test").glob("*.yaml"))}


def copy_of(spec, shift_m: float) -> Layout:
    """A layout placing the spec's objects where the spec does (shifted along x), seen from its camera."""
    things = []
    for o in spec.objects:
        pose = np.array(o.pose)
        pose[0, 3] += shift_m
        things.append(Thing(o.name, o.kind, pose))
    eye, target = np.asarray(spec.camera.eye, float), np.asarray(spec.camera.target, float)
    return Layout(0, things, [View(eye + [shift_m, 0, 0], target + [shift_m, 0, 0], 55.0, 0.0)],
                  np.array([0.0, 0.0, -1.0]), 0.004, 90)


def test_the_same_seed_renders_the_same_arrays_and_another_seed_others():
    a, _ = dataset.build_set([104729, 104730], CFG, CORPUS, progress=False)
    b, _ = dataset.build_set([104729, 104730], CFG, CORPUS, progress=False)
    assert len(a) == len(b) == 4          # two views of each layout
    for x, y in zip(a, b):
        for key in ("rgb", "depth", "instance", "category", "K"):
            assert np.array_equal(getattr(x, key), getattr(y, key)), key
    assert not np.array_equal(a[0].rgb, a[2].rgb)        # another layout
    assert not np.array_equal(a[0].rgb, a[1].rgb)        # another view of the same layout


def test_labels_agree_with_the_geometry():
    s = dataset.build_set([104731], CFG, CORPUS, progress=False)[0][0]
    assert s.rgb.shape == (36, 48, 3) and s.depth.shape == s.instance.shape == s.category.shape == (36, 48)
    assert s.depth.min() >= 0 and (s.depth > 0).mean() > 0.9
    # one category per instance, the room is background, the table is always there
    for k in np.unique(s.instance):
        cats = np.unique(s.category[s.instance == k])
        assert len(cats) == 1 and ((k == 0) == (cats[0] == 0))
    assert CATEGORIES.index("table") in np.unique(s.category)
    # the focal length follows the view's field of view (K of the image's own size)
    assert s.K[0, 2] == 24 and s.K[1, 2] == 18 and 48 / (2 * np.tan(np.radians(35))) <= s.K[0, 0] <= 48 / (2 * np.tan(np.radians(20)))


@pytest.mark.parametrize("name", ["cutting_avocado", "slicing_pizza_large"])
def test_a_near_copy_of_a_corpus_scene_is_refused(name, monkeypatch):
    spec = CORPUS[name]
    assert near_copy(copy_of(spec, 0.01), spec, CFG.near_copy_layout_m, CFG.near_copy_camera_m)
    assert not near_copy(copy_of(spec, 0.3), spec, CFG.near_copy_layout_m, CFG.near_copy_camera_m)
    assert dataset.corpus_copy(copy_of(spec, 0.01), CORPUS, CFG) is not None
    # build_set draws, checks, and skips the copy (recording the seed and what it copied)
    monkeypatch.setattr(dataset, "draw_layout", lambda seed, hfov, views: copy_of(spec, 0.01) if seed == 5 else draw_layout(seed, hfov, views))
    samples, refused = dataset.build_set([5, 104729], CFG, CORPUS, progress=False)
    assert [r["seed"] for r in refused] == [5] and len(samples) == CFG.views
    assert all(s.seed == 104729 for s in samples)


def test_drawn_layouts_copy_no_corpus_scene():
    for seed in range(104729, 104729 + 40):
        assert dataset.corpus_copy(draw_layout(seed, CFG.hfov_deg, 2), CORPUS, CFG) is None
