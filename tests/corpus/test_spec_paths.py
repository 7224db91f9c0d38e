"""Scene spec paths and the camera wobble (issue 19): relative spec paths resolve from the repository
root whatever the current folder, a scene name cannot leave the scenes folder, and an infinite or
NaN wobble is refused before anything renders."""
import pathlib

import pytest
import yaml

from psag.config import ConfigError, load_config
from psag.corpus.config import CorpusConfig
from psag.corpus.errors import CorpusError
from psag.corpus.scene import SCENES_DIR, load_spec, resolve_spec_path

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_a_relative_spec_path_resolves_from_the_repository_root(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)          # the current folder has no psag/ below it
    rel = "psag/corpus/scenes/rolling_dough.yaml"
    assert resolve_spec_path(rel) == ROOT / rel
    assert load_spec(rel, video="v").task == load_spec("rolling_dough", video="v").task


@pytest.mark.parametrize("name", ["../scene", "test/../../scene", "../../params"])
def test_a_scene_name_may_not_leave_the_scenes_folder(name):
    with pytest.raises(CorpusError, match="may not leave"):
        resolve_spec_path(name)


def test_names_inside_the_scenes_folder_still_resolve():
    assert resolve_spec_path("test/rolling_dough_large") == SCENES_DIR / "test" / "rolling_dough_large.yaml"


@pytest.mark.parametrize("key, value", [("shake_m", ".inf"), ("shake_m", ".nan"), ("shake_deg", ".inf"),
                                        ("shake_m", "-0.001")])
def test_an_unbounded_wobble_is_refused_naming_the_key(tmp_path, key, value):
    path = tmp_path / "params.yaml"
    path.write_text(f"corpus:\n  videos: {{v: {{scene: rolling_dough}}}}\n  render: {{{key}: {value}}}\n")
    with pytest.raises(ConfigError, match=rf"render\.{key} must be a finite"):
        load_config("corpus", CorpusConfig, path)


@pytest.mark.parametrize("video", ["vidéo", "../up", "a b", ".hidden"])
def test_one_video_id_rule_at_config_load(tmp_path, video):
    """The id rule of the flow (psag.stage.check_id) is the config's: a bad id stops before any server starts."""
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump({"corpus": {"videos": {video: {"scene": "rolling_dough"}}}}, allow_unicode=True))
    with pytest.raises(ConfigError, match="must be letters, digits"):
        load_config("corpus", CorpusConfig, path)
