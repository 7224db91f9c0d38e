"""Scene specs: every shipped spec loads and builds; bad specs fail naming the video and the key."""
import pathlib

import numpy as np
import pytest

from psag.corpus import CorpusError
from psag.corpus.config import CorpusConfig, SimulationConfig
from psag.corpus.scene import SCENES_DIR, TASKS, load_spec
from psag.corpus.world import build_world

SPECS = sorted(p.relative_to(SCENES_DIR).with_suffix("").as_posix() for p in SCENES_DIR.rglob("*.yaml"))


def test_every_task_has_a_demonstration_and_novel_test_scenes():
    for task in TASKS:
        assert task in SPECS
        tests = [s for s in SPECS if s.startswith(f"test/{task}")]
        assert len(tests) >= 2, f"{task}: needs novel test scenes, has {tests}"
        demo = load_spec(task)
        for t in tests:
            novel = load_spec(t)
            assert novel.task == task
            # a novel instance differs from the demonstration in geometry, appearance or physics
            changed = {o.name for o in novel.objects for d in demo.objects
                       if o.name == d.name and (o.size != d.size or o.color != d.color or o.material != d.material
                                                or o.kind != d.kind)}
            assert changed or {o.kind for o in novel.objects} != {o.kind for o in demo.objects}, t


@pytest.mark.parametrize("name", SPECS)
def test_spec_builds_a_simulation_scene_with_particles_inside_its_box(name):
    cfg = CorpusConfig(sim=SimulationConfig(res=24, particles=800, dt=1e-3))
    world = build_world(load_spec(name), cfg, seed=1, video=name)
    lo, hi = np.asarray(world.sim_scene.config.box_lo), np.asarray(world.sim_scene.config.box_hi)
    for body in world.sim_scene.bodies:
        assert len(body.points) > 100
        assert np.all(body.points > lo) and np.all(body.points < hi)
    # the particle budget sets the lattice: about `particles` in all
    n = sum(len(b.points) for b in world.sim_scene.bodies)
    assert 0.7 * 800 < n < 1.3 * 800


def _write(tmp_path: pathlib.Path, text: str) -> str:
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    return str(p)


BASE = """task: rolling_dough
camera: {eye: [0.3, -0.3, 0.3], target: [0, 0, 0]}
sim_box: {lo: [-0.1, -0.1, 0.0], hi: [0.1, 0.1, 0.1]}
script: {name: roll, tool: pin, radius: 0.02, press_z: 0.05}
success: {check: flatten, body: dough}
objects:
  - {name: pin, kind: rolling_pin, role: tool, physics: tool, pos: [0, 0, 0.08]}
"""


@pytest.mark.parametrize("extra, words", [
    ("  - {name: dough, kind: dough, role: object, physics: material}\n", ["objects.dough.material", "preset"]),
    ("  - {name: dough, kind: pastry, role: object}\n", ["objects.dough.kind", "'pastry'"]),
    ("  - {name: dough, kind: dough, colour: [1, 0, 0]}\n", ["objects.dough.colour", "unknown key"]),
    ("  - {name: dough, kind: dough, pos: [0, 0]}\n", ["objects.dough.pos", "expected 3 items"]),
    ("  - {name: dough, kind: dough, friction: high}\n", ["objects.dough.friction", "expected float"]),
    ("  - {name: dough, kind: dough, role: chef}\n", ["objects.dough.role", "'chef'"]),
    ("  - {name: hand, kind: hand, grasps: spoon}\n", ["objects.hand", "unknown object 'spoon'"]),
])
def test_bad_specs_fail_with_the_video_and_the_key(tmp_path, extra, words):
    with pytest.raises(CorpusError) as err:
        load_spec(_write(tmp_path, BASE + extra), video="my_video")
    msg = str(err.value)
    assert "my_video" in msg
    for w in words:
        assert w in msg


def test_a_spec_without_a_required_key_names_the_file_and_the_key(tmp_path):
    path = _write(tmp_path, BASE.replace("success: {check: flatten, body: dough}\n", ""))
    with pytest.raises(CorpusError) as err:
        load_spec(path, video="v")
    assert path in str(err.value) and "success: missing required key" in str(err.value)


def test_a_missing_spec_and_a_bad_size_parameter_are_named(tmp_path):
    with pytest.raises(CorpusError, match="no_such_scene"):
        load_spec("no_such_scene", video="v")
    spec = load_spec(_write(tmp_path, BASE + "  - {name: dough, kind: dough, role: object, physics: material,"
                                              " size: {radius: 0.04, heigth: 0.03}, material: {preset: dough}}\n"))
    with pytest.raises(CorpusError, match="objects.dough.size.*heigth"):
        build_world(spec, CorpusConfig(sim=SimulationConfig(res=24, particles=500)), 0, "v")


def _same(value, raw) -> bool:
    """`value` (a parsed field) equals `raw` (the YAML's), tuples and lists alike, ints as floats."""
    if isinstance(raw, (list, tuple)):
        return isinstance(value, (list, tuple)) and len(value) == len(raw) and all(map(_same, value, raw))
    if isinstance(raw, dict):
        return isinstance(value, dict) and value.keys() == raw.keys() and all(_same(value[k], raw[k]) for k in raw)
    return value == raw and type(value) in (type(raw), float)


@pytest.mark.parametrize("name", SPECS)
def test_every_spec_field_holds_the_yaml_value_or_the_default(name):
    import dataclasses

    import yaml

    from psag.corpus.scene import BoxSpec, CameraSpec, ObjectSpec

    path = SCENES_DIR / f"{name}.yaml"
    raw = yaml.safe_load(path.read_text())
    spec = load_spec(name)
    assert spec.name == path.stem and spec.source == str(path) and spec.task == raw["task"]
    assert spec.script == raw["script"] and spec.success == raw["success"]
    assert spec.prompt == raw.get("prompt", "") and _same(spec.light, raw.get("light", [-0.35, 0.45, -1.0]))
    for part, cls in ((spec.camera, CameraSpec), (spec.sim_box, BoxSpec)):
        given = raw["camera" if cls is CameraSpec else "sim_box"]
        for f in dataclasses.fields(cls):
            assert _same(getattr(part, f.name), given.get(f.name, f.default)), (f.name, given)
    assert [o.name for o in spec.objects] == [o["name"] for o in raw["objects"]]
    by_name = {o["name"]: o for o in raw["objects"]}
    for o, given in zip(spec.objects, raw["objects"]):
        for f in dataclasses.fields(ObjectSpec):
            default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
            source = by_name[given["fills"]] if f.name in ("pos", "rpy_deg") and "fills" in given else given
            expected = source.get(f.name, default if source is given else [0, 0, 0])
            assert _same(getattr(o, f.name), expected), (o.name, f.name, getattr(o, f.name), expected)
