"""Scene specs as data: YAML files under psag/corpus/scenes/ (or any path) describing one scene.

A spec names the task, the camera, the simulation box, every object (kind, size, pose, appearance,
physics, role) and the scripted demonstration with its success check. `load_spec` reads and checks
one; `build_objects` turns its objects into seeded geometry. To add your own scene, copy a spec,
change it, and point a `corpus.videos.<id>.scene` entry of params.yaml (or a test-scene list) at it.
"""
from __future__ import annotations

import hashlib
import pathlib
from dataclasses import dataclass, field

import numpy as np
import yaml

from psag.contracts.psag_tables import ROLES
from psag.corpus.errors import CorpusError
from psag.corpus.objects import KINDS, Geometry, build
from psag.geometry import pose_matrix, quat_euler_deg

SCENES_DIR = pathlib.Path(__file__).parent / "scenes"
REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]   # relative spec paths start here, as the README says
PHYSICS = ("none", "static", "tool", "material")
TASKS = ("cutting_avocado", "cutting_vegetable", "pouring_liquid", "rolling_dough", "slicing_pizza")


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    kind: str
    role: str = "other"
    physics: str = "none"
    label: str = ""
    pos: tuple = (0.0, 0.0, 0.0)
    rpy_deg: tuple = (0.0, 0.0, 0.0)
    size: dict = field(default_factory=dict)
    color: tuple | None = None
    material: dict | None = None          # {preset: name, <field>: value, ...}
    exclude: tuple = ()                   # material bodies: objects whose solids stay empty
    fills: str | None = None              # liquids: the container whose cavity they fill (pose = its pose)
    friction: float = 0.5
    grasps: str | None = None             # hands: the object held; it moves with it
    closure: float = 1.0                  # hands: finger closure in the final grasp
    approach: tuple = (0.0, 0.0, 0.1)     # hands: start offset (world) before reaching the grasp

    @property
    def quat(self) -> np.ndarray:
        return quat_euler_deg(self.rpy_deg)

    @property
    def pose(self) -> np.ndarray:
        return pose_matrix(self.pos, self.quat)


@dataclass(frozen=True)
class SceneSpec:
    name: str
    task: str
    objects: tuple[ObjectSpec, ...]
    camera: dict
    sim_box: dict
    script: dict
    success: dict
    prompt: str = ""
    light: tuple = (-0.35, 0.45, -1.0)
    source: str = ""
    digest: str = ""                      # content hash of the spec file (part of the cache key)

    def object(self, name: str) -> ObjectSpec:
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(name)

    def names(self, physics: str | None = None, role: str | None = None) -> list[str]:
        return [o.name for o in self.objects
                if (physics is None or o.physics == physics) and (role is None or o.role == role)]

    def detection_prompt(self) -> str:
        """The categories a person would type for this demonstration (the spec's `prompt` if set): those
        of the objects the task involves (roles hand, tool, object, receptacle) and the work surface
        the graph anchors on (psag.corpus.prompt.SUPPORT); no hidden part (the pit), no distractor."""
        if self.prompt:
            return self.prompt
        from psag.corpus.prompt import SUPPORT, format_prompt
        labels = []
        for o in self.objects:
            label = o.label or o.kind
            if (o.role != "other" or label == SUPPORT) and label not in labels:
                labels.append(label)
        return format_prompt(labels)


def resolve_spec_path(scene: str, root: pathlib.Path | None = None) -> pathlib.Path:
    """A spec named `scene`: a path to a YAML file (relative ones from the repository root, not the
    current folder), or a name under psag/corpus/scenes/ (which may not leave that folder)."""
    p = pathlib.Path(scene)
    root = REPO_ROOT if root is None else root
    cands = [p if p.is_absolute() else root / p] if p.suffix in (".yaml", ".yml") else []
    named = SCENES_DIR / f"{scene}.yaml"
    if not p.suffix:
        if not named.resolve().is_relative_to(SCENES_DIR.resolve()):
            raise CorpusError(f"scene spec {scene!r}: a scene name may not leave {SCENES_DIR} "
                              "(give a path to a .yaml file instead)")
        cands.append(named)
    for cand in cands:
        if cand.is_file():
            return cand
    raise CorpusError(f"scene spec {scene!r}: no file {cands[0] if cands else named}")


def spec_path(scene: str) -> pathlib.Path:
    """The spec file `scene` names; where it would be if it is missing (reading it then fails, naming it)."""
    try:
        return resolve_spec_path(scene)
    except CorpusError:
        p = pathlib.Path(scene)
        return (p if p.is_absolute() else REPO_ROOT / p) if p.suffix in (".yaml", ".yml") else SCENES_DIR / f"{scene}.yaml"


def load_spec(scene: str, video: str = "") -> SceneSpec:
    """Read and check the spec `scene`; errors name the video and what is wrong."""
    who = f"video {video!r}: " if video else ""
    path = resolve_spec_path(scene)
    raw_text = path.read_bytes()
    try:
        raw = yaml.safe_load(raw_text)
    except yaml.YAMLError as exc:
        raise CorpusError(f"{who}scene spec {path}: not valid YAML ({exc})") from None
    if not isinstance(raw, dict):
        raise CorpusError(f"{who}scene spec {path}: top level must be a mapping")
    try:
        return _parse(raw, path, hashlib.sha256(raw_text).hexdigest())
    except (KeyError, TypeError, ValueError) as exc:
        raise CorpusError(f"{who}scene spec {path}: {exc}") from None


def _vec(v, n: int, key: str) -> tuple:
    if not (isinstance(v, (list, tuple)) and len(v) == n and all(isinstance(x, (int, float)) for x in v)):
        raise ValueError(f"{key} must be a list of {n} numbers, got {v!r}")
    return tuple(float(x) for x in v)


_OBJECT_KEYS = {f for f in ObjectSpec.__dataclass_fields__}
_SCENE_KEYS = {"task", "objects", "camera", "sim_box", "script", "success", "prompt", "light"}


def _parse(raw: dict, path: pathlib.Path, digest: str) -> SceneSpec:
    unknown = set(raw) - _SCENE_KEYS
    if unknown:
        raise ValueError(f"unknown key {sorted(unknown)[0]!r} (allowed: {sorted(_SCENE_KEYS)})")
    for key in ("task", "objects", "camera", "sim_box", "script", "success"):
        if key not in raw:
            raise ValueError(f"missing key {key!r}")
    objects = []
    for i, o in enumerate(raw["objects"]):
        where = f"objects[{i}]"
        if not isinstance(o, dict) or "name" not in o or "kind" not in o:
            raise ValueError(f"{where}: needs at least 'name' and 'kind'")
        where = f"objects.{o['name']}"
        bad = set(o) - _OBJECT_KEYS
        if bad:
            raise ValueError(f"{where}: unknown key {sorted(bad)[0]!r} (allowed: {sorted(_OBJECT_KEYS)})")
        if o["kind"] != "hand" and o["kind"] not in KINDS:
            raise ValueError(f"{where}: unknown kind {o['kind']!r} (kinds: {sorted(KINDS)}, hand)")
        kw = dict(o)
        for key, n in (("pos", 3), ("rpy_deg", 3), ("color", 3), ("approach", 3)):
            if key in kw and kw[key] is not None:
                kw[key] = _vec(kw[key], n, f"{where}.{key}")
        kw["exclude"] = tuple(kw.get("exclude", ()))
        spec = ObjectSpec(**kw)
        if spec.role not in ROLES:
            raise ValueError(f"{where}.role: {spec.role!r} is not one of {ROLES}")
        if spec.physics not in PHYSICS:
            raise ValueError(f"{where}.physics: {spec.physics!r} is not one of {PHYSICS}")
        if spec.fills is not None:
            holder = next((x for x in raw["objects"] if x.get("name") == spec.fills), {})
            spec = ObjectSpec(**{**kw, "pos": _vec(holder.get("pos", (0, 0, 0)), 3, f"{where}.pos"),
                                 "rpy_deg": _vec(holder.get("rpy_deg", (0, 0, 0)), 3, f"{where}.rpy_deg")})
        if spec.physics == "material" and not (spec.material and "preset" in spec.material):
            raise ValueError(f"{where}.material: a material body needs {{preset: <name>, ...}}")
        objects.append(spec)
    names = [o.name for o in objects]
    if len(set(names)) != len(names):
        raise ValueError(f"object names repeat: {sorted(n for n in set(names) if names.count(n) > 1)}")
    for o in objects:
        for ref in (o.grasps, o.fills, *o.exclude):
            if ref is not None and ref not in names:
                raise ValueError(f"objects.{o.name}: refers to unknown object {ref!r}")
    box = raw["sim_box"]
    _vec(box.get("lo"), 3, "sim_box.lo"), _vec(box.get("hi"), 3, "sim_box.hi")
    if not all(h > l for l, h in zip(box["lo"], box["hi"])):
        raise ValueError("sim_box: hi must exceed lo on every axis")
    cam = raw["camera"]
    _vec(cam.get("eye"), 3, "camera.eye"), _vec(cam.get("target"), 3, "camera.target")
    if raw["task"] not in TASKS:
        raise ValueError(f"task {raw['task']!r} is not one of {TASKS}")
    return SceneSpec(name=path.stem, task=raw["task"], objects=tuple(objects), camera=dict(cam),
                     sim_box=dict(box), script=dict(raw["script"]), success=dict(raw["success"]),
                     prompt=raw.get("prompt", ""), light=_vec(raw.get("light", (-0.35, 0.45, -1.0)), 3, "light"),
                     source=str(path), digest=digest)


def build_objects(spec: SceneSpec, seed: int) -> dict[str, Geometry]:
    """Seeded geometry of every non-hand object (each object draws from its own stream)."""
    out = {}
    for i, o in enumerate(spec.objects):
        if o.kind == "hand":
            continue
        rng = np.random.default_rng([seed, i])
        try:
            geom = build(o.kind, dict(o.size), rng)
        except TypeError as exc:
            raise CorpusError(f"scene {spec.name!r}: objects.{o.name}.size: {exc}") from None
        if o.color is not None:
            geom.color = o.color
        out[o.name] = geom
    return out
