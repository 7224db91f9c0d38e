"""The `learned` perceive backend on a ci corpus video whose ground truth was removed: it sees the
video, the calibration and the prompt only, and returns what every backend returns."""
import dataclasses
import json
import shutil
import types

import numpy as np
import pytest

import psag.corpus.stage as corpus
from psag.config import load_config
from psag.corpus.reader import CorpusVideo
from psag.corpus.scene import SCENES_DIR
from psag.perception.backends import BACKENDS, check_output, make_backend
from psag.perception.backends.learned import LearnedBackend, LearnedConfig, category_of, prompt_categories
from psag.perception.errors import PerceptionError
from psag.perception.video import read_video
from psag.vision.config import DatasetConfig, NetsConfig, TrainConfig, VisionConfig
from psag.vision.nets import CATEGORIES
from psag.vision.train import train

ROOT = SCENES_DIR.parents[2]
GROUND_TRUTH = ("gt.zarr", "nodes.parquet", "edges.parquet", "wrench.parquet")


@pytest.fixture(scope="module")
def video_without_ground_truth(tmp_path_factory):
    cfg = load_config("corpus", corpus.CorpusConfig, ROOT / "params.yaml", profile="ci")
    cfg = dataclasses.replace(cfg, videos={"rolling_dough": dataclasses.replace(cfg.videos["rolling_dough"], seconds=0.5)})
    root = tmp_path_factory.mktemp("corpus")
    corpus.run_video(cfg, "rolling_dough", root / "rendered" / "rolling_dough", progress=False)
    d = root / "user" / "rolling_dough"
    shutil.copytree(root / "rendered" / "rolling_dough", d)
    # the camera's calibration stays beside the video (calibration.yaml, as a user gives it); every
    # ground-truth file goes
    assert CorpusVideo(d).calibration().K.shape == (3, 3)
    for name in GROUND_TRUTH:
        p = d / name
        shutil.rmtree(p) if p.is_dir() else p.unlink(missing_ok=True)
    assert not CorpusVideo(d).has_ground_truth
    return d


@pytest.fixture(scope="module")
def models_dir(tmp_path_factory):
    cfg = VisionConfig(dataset=DatasetConfig(scenes=2, val_scenes=1, views=1, width=40, height=30, supersample=1),
                       nets=NetsConfig((4, 8), (4, 8)), train=TrainConfig(epochs=1, batch=2))
    out = tmp_path_factory.mktemp("vision")
    specs = {"scene:rolling_dough": SCENES_DIR / "rolling_dough.yaml"}
    r = train(cfg, specs, out, progress=False)
    assert set(r.facts) >= {"render_seconds", "train_seconds", "train_cpu_seconds"}
    assert json.loads((out / "summary.json").read_text())["train_images"] == 2
    return out


def test_well_formed_outputs_from_the_video_alone(video_without_ground_truth, models_dir, monkeypatch):
    def refuse(self):
        raise AssertionError("the learned backend opened ground truth")
    monkeypatch.setattr(CorpusVideo, "ground_truth", refuse)
    video = read_video(video_without_ground_truth, "rolling_dough")
    video = dataclasses.replace(video, source_dir=None)            # nothing but frames, K, prompt
    cfg = types.SimpleNamespace(backend="learned", learned=LearnedConfig(models_dir=str(models_dir), batch=2))
    backend = make_backend(cfg)
    assert isinstance(backend, LearnedBackend) and BACKENDS["learned"].startswith("psag.perception.backends.learned")
    out = check_output(video, backend.perceive(video, progress=False), "learned")
    assert len(out) == len(video.frames) >= 2
    H, W = video.shape
    for fp in out:
        assert fp.depth.shape == (H, W) and fp.depth.dtype == np.float32 and fp.depth.min() > 0
        for d in fp.detections:
            assert d.label in video.labels and 0 <= d.score <= 1 and d.mask.any()


def test_missing_models_and_a_prompt_of_no_category_are_named(video_without_ground_truth, models_dir, tmp_path):
    with pytest.raises(PerceptionError, match="run `psag run vision`"):
        LearnedBackend(types.SimpleNamespace(learned=LearnedConfig(models_dir=str(tmp_path / "none"))))
    video = dataclasses.replace(read_video(video_without_ground_truth, "rolling_dough"), labels=("spoon", "sky"))
    backend = LearnedBackend(types.SimpleNamespace(learned=LearnedConfig(models_dir=str(models_dir))))
    with pytest.raises(PerceptionError, match="names no category"):
        backend.perceive(video, progress=False)


def test_prompt_words_select_categories_of_the_vocabulary():
    vocab = CATEGORIES[1:]
    assert category_of("rolling pin", vocab) == "rolling_pin" and category_of("Hands", vocab) == "hand"
    assert category_of("water", vocab) == "liquid" and category_of("tomatoes", vocab) == "tomato"
    assert category_of("spoon", vocab) is None
    assert prompt_categories(("knife", "avocado", "hand", "spoon"), vocab) == {
        "knife": "knife", "avocado": "avocado", "hand": "hand"}
