"""psag.config: profile merging, typed conversion and the errors that name the dotted key."""
import dataclasses
import math
import pathlib
import textwrap
from typing import Literal, Optional

import pytest

from psag.config import ConfigError, deep_merge, load_config, to_plain


@dataclasses.dataclass(frozen=True)
class Render:
    width: int = 320
    height: int = 240
    fps: float = 15.0


@dataclasses.dataclass(frozen=True)
class Video:
    task: Literal["pouring", "cutting"]
    seed: int = 0
    viscosity: Optional[float] = None


@dataclasses.dataclass(frozen=True)
class Section:
    render: Render = Render()
    box: tuple[float, float, float] = (1.0, 1.0, 1.0)
    names: tuple[str, ...] = ()
    videos: dict[str, Video] = dataclasses.field(default_factory=dict)
    tags: list[str] = dataclasses.field(default_factory=list)
    out: pathlib.Path = pathlib.Path("data")
    stop: float = math.inf


def write(tmp_path, text):
    path = tmp_path / "params.yaml"
    path.write_text(textwrap.dedent(text))
    return path


BASE = """
    profile: default
    corpus:
      render: {width: 320}
      box: [1, 2, 3]
      videos:
        pour: {task: pouring, viscosity: 0.1}
        cut: {task: cutting}
    profiles:
      ci:
        corpus:
          render: {width: 64, height: 48}
          videos: {pour: {seed: 7}}
      default:
        corpus: {}
      paper:
        corpus: {render: {width: 1280}}
"""


def test_profile_deep_merges_over_section(tmp_path):
    path = write(tmp_path, BASE)
    cfg = load_config("corpus", Section, path, profile="ci")
    # ci overrides width and height; fps keeps the dataclass default
    assert cfg.render == Render(width=64, height=48, fps=15.0)
    # merge is per key inside nested mappings: seed from ci, viscosity kept from the section
    assert cfg.videos["pour"] == Video(task="pouring", seed=7, viscosity=0.1)
    assert cfg.videos["cut"] == Video(task="cutting")
    assert cfg.box == (1.0, 2.0, 3.0) and all(isinstance(v, float) for v in cfg.box)
    assert cfg.stop == math.inf and cfg.out == pathlib.Path("data")


def test_profile_precedence_argument_env_file(tmp_path, monkeypatch):
    path = write(tmp_path, BASE)
    monkeypatch.delenv("PSAG_PROFILE", raising=False)
    assert load_config("corpus", Section, path).render.width == 320        # file: default
    monkeypatch.setenv("PSAG_PROFILE", "paper")
    assert load_config("corpus", Section, path).render.width == 1280       # env beats file
    assert load_config("corpus", Section, path, profile="ci").render.width == 64  # argument beats env


def test_config_is_frozen(tmp_path):
    cfg = load_config("corpus", Section, write(tmp_path, BASE), profile="default")
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.render.width = 1


@pytest.mark.parametrize("snippet, key, expected", [
    ("corpus: {rendr: {width: 1}}", "corpus.rendr", "unknown key"),
    ("corpus: {render: {widht: 1}}", "corpus.render.widht", "unknown key"),
    ("corpus: {render: {width: 1.5}}", "corpus.render.width", "expected int"),
    ("corpus: {render: {width: true}}", "corpus.render.width", "expected int"),
    ("corpus: {render: {fps: fast}}", "corpus.render.fps", "expected float"),
    ("corpus: {box: [1, 2]}", "corpus.box", "expected 3 items"),
    ("corpus: {box: [1, 2, x]}", "corpus.box[2]", "expected float"),
    ("corpus: {names: [a, 3]}", "corpus.names[1]", "expected str"),
    ("corpus: {videos: {pour: {task: boiling}}}", "corpus.videos.pour.task", "expected one of"),
    ("corpus: {videos: {pour: {}}}", "corpus.videos.pour.task", "missing required key"),
    ("corpus: {videos: {pour: {task: pouring, viscosity: thick}}}", "corpus.videos.pour.viscosity", "expected"),
    ("corpus: {videos: [pour]}", "corpus.videos", "expected dict"),
    ("corpus: {render: 5}", "corpus.render", "expected a mapping"),
    ("corpus: {tags: yes}", "corpus.tags", "expected list"),
])
def test_bad_keys_name_the_dotted_key(tmp_path, snippet, key, expected):
    path = write(tmp_path, f"profile: default\n{snippet}\nprofiles: {{default: {{}}}}\n")
    with pytest.raises(ConfigError) as err:
        load_config("corpus", Section, path)
    message = str(err.value)
    assert f"{key}:" in message and expected in message and str(path) in message


def test_bad_key_from_a_profile_is_named_with_the_profile(tmp_path):
    path = write(tmp_path, BASE.replace("render: {width: 64, height: 48}", "render: {width: 64, hieght: 48}"))
    with pytest.raises(ConfigError, match=r"profile 'ci'.*corpus\.render\.hieght: unknown key"):
        load_config("corpus", Section, path, profile="ci")


def test_unknown_profile_and_missing_section(tmp_path):
    path = write(tmp_path, BASE)
    with pytest.raises(ConfigError, match="unknown profile 'gpu'.*ci, default, paper"):
        load_config("corpus", Section, path, profile="gpu")
    with pytest.raises(ConfigError, match="no section 'robot'"):
        load_config("robot", Section, path)
    with pytest.raises(ConfigError, match="not found"):
        load_config("corpus", Section, tmp_path / "missing.yaml")


def test_post_init_errors_become_config_errors(tmp_path):
    @dataclasses.dataclass(frozen=True)
    class Positive:
        n: int = 1

        def __post_init__(self):
            if self.n <= 0:
                raise ValueError("n must be positive")

    path = write(tmp_path, "profile: default\ncorpus: {n: -2}\nprofiles: {default: {}}\n")
    with pytest.raises(ConfigError, match="corpus: n must be positive"):
        load_config("corpus", Positive, path)


def test_not_a_frozen_dataclass_is_refused(tmp_path):
    @dataclasses.dataclass
    class Loose:
        n: int = 1

    with pytest.raises(TypeError, match="frozen"):
        load_config("corpus", Loose, write(tmp_path, BASE))


def test_deep_merge_and_to_plain():
    assert deep_merge({"a": {"b": 1, "c": 2}, "d": 1}, {"a": {"c": 3}, "e": 4}) == {
        "a": {"b": 1, "c": 3}, "d": 1, "e": 4}
    assert deep_merge({"a": {"b": 1}}, {"a": 5}) == {"a": 5}
    plain = to_plain(Section(box=(1.0, 2.0, 3.0), videos={"p": Video(task="pouring")}))
    assert plain["box"] == [1.0, 2.0, 3.0] and plain["videos"]["p"]["task"] == "pouring"
    assert plain["stop"] == "inf" and plain["out"] == "data"


def test_repository_params_file_has_the_three_profiles():
    root = pathlib.Path(__file__).resolve().parents[1]
    import yaml
    params = yaml.safe_load((root / "params.yaml").read_text())
    assert params["profile"] in params["profiles"]
    assert {"ci", "default", "paper"} <= set(params["profiles"])


# other YAML files through the same path (scene specs, robot scenarios): psag.config.load_yaml

@dataclasses.dataclass(frozen=True)
class Turn:
    """A YAML form unlike the fields: `deg` in the file, radians in the object."""
    rad: float

    @classmethod
    def from_config(cls, data, key):
        from psag.config import from_mapping
        return cls(math.radians(from_mapping(_Deg, data, key).deg))


@dataclasses.dataclass(frozen=True)
class _Deg:
    deg: float


@dataclasses.dataclass(frozen=True)
class Joint:
    name: str
    limit: float
    turn: Turn = Turn(0.0)

    def __post_init__(self):
        if not self.limit > 0:
            raise ValueError(f"limit: must be positive, got {self.limit}")


@dataclasses.dataclass(frozen=True)
class Part:
    name: str
    mass: float = 1.0


@dataclasses.dataclass(frozen=True)
class Robot:
    name: str
    joints: tuple[Joint, ...] = dataclasses.field(default=(), metadata={"psag.keyed": True})
    parts: tuple[Part, ...] = ()
    source: str = ""


def _load(tmp_path, text):
    from psag.config import load_yaml
    path = tmp_path / "robot.yaml"
    path.write_text(textwrap.dedent(text))
    return load_yaml(path, Robot, {"source": "given"}), path


def test_a_yaml_file_reads_into_dataclasses_with_keyed_items_own_forms_and_given_fields(tmp_path):
    from psag.config import keyed
    assert dataclasses.fields(Robot)[1].metadata == keyed(()).metadata
    robot, _ = _load(tmp_path, """
        name: arm
        joints:
          shoulder: {limit: 2, turn: {deg: 90}}
          elbow: {limit: 1.5}
        parts: [{name: link, mass: 2}]
    """)
    assert robot == Robot("arm", (Joint("shoulder", 2.0, Turn(math.pi / 2)), Joint("elbow", 1.5)),
                          (Part("link", 2.0),), "given")


@pytest.mark.parametrize("text, message", [
    ("name: arm\njoints: {elbow: {limit: 1, limt: 2}}\n", "joints.elbow.limt: unknown key"),
    ("name: arm\njoints: {elbow: {name: x, limit: 1}}\n", "joints.elbow.name: unknown key"),
    ("name: arm\njoints: {elbow: {}}\n", "joints.elbow.limit: missing required key"),
    ("name: arm\njoints: {elbow: {limit: -1}}\n", "joints.elbow.limit: must be positive, got -1.0"),
    ("name: arm\njoints: {elbow: {limit: 1, turn: {deg: right}}}\n", "joints.elbow.turn.deg: expected float"),
    ("name: arm\nparts: [{name: link, mass: heavy}]\n", "parts.link.mass: expected float"),
    ("name: arm\nparts: [{mass: 1}]\n", "parts[0].name: missing required key"),
    ("name: arm\nsource: mine\n", "source: unknown key"),
    ("joints: {}\n", "name: missing required key"),
    ("- a list\n", "top level must be a mapping"),
])
def test_a_bad_yaml_file_names_the_file_and_the_dotted_key(tmp_path, text, message):
    with pytest.raises(ConfigError) as err:
        _load(tmp_path, text)
    assert str(err.value).startswith(str(tmp_path / "robot.yaml")) and message in str(err.value), str(err.value)
