"""The stage code hash: what is code re-runs every item, what is data re-runs the items that read it."""
import pathlib

from flows.hashing import code_version
from flows.stage_flow import code_files
from psag import stages
from psag.config import load_config

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _package(tmp_path):
    (tmp_path / "pkg" / "scenes").mkdir(parents=True)
    (tmp_path / "pkg" / "stage.py").write_text("A = 1\n")
    (tmp_path / "pkg" / "scenes" / "one.yaml").write_text("task: one\n")
    return tmp_path


def test_an_excluded_data_folder_leaves_the_code_version_alone(tmp_path):
    root = _package(tmp_path)
    both = lambda: (code_version(["pkg"], root), code_version(["pkg"], root, exclude=["pkg/scenes"]))
    full, code = both()
    (root / "pkg" / "scenes" / "one.yaml").write_text("task: one, edited\n")
    full2, code2 = both()
    assert full2 != full and code2 == code
    (root / "pkg" / "stage.py").write_text("A = 2\n")
    assert both()[1] != code


def test_each_corpus_video_names_its_scene_spec_among_its_inputs():
    # the scene folder is out of the corpus code hash, so each video's own spec must be an input
    import psag.corpus.stage as corpus
    cfg = load_config("corpus", corpus.CorpusConfig, str(ROOT / "params.yaml"), "ci")
    scenes = (ROOT / "psag" / "corpus" / "scenes").resolve()
    assert not any("scenes" in f for f in code_files(stages.get("corpus")))
    for video in corpus.list_videos(cfg):
        inputs = [pathlib.Path(p).resolve() for p in corpus.video_inputs(cfg, video)]
        assert any(p.parent == scenes and p.suffix == ".yaml" for p in inputs), (video, inputs)
