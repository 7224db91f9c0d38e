"""Scene specs as data: YAML files under psag/corpus/scenes/ (or any path) describing one scene.

A spec names the task, the camera, the simulation box, every object (kind, size, pose, appearance,
physics, role) and the scripted demonstration with its success check. `load_spec` reads and checks
one through psag.config (an unknown key, a wrong type or a missing key names the file and the
key); `build_objects` turns its objects into seeded geometry. To add your own scene, copy a spec, change it, and point a `corpus.videos.<id>.scene` entry of params.yaml (or a test-scene list) at it.
"""
from __future__ import annotations

import dataclasses
import hashlib
import pathlib
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from psag.contracts.psag_tables import ROLES
from psag.config import ConfigError, load_yaml
from psag.corpus.errors import CorpusError
from psag.corpus.objects import KINDS, Geometry, build
from psag.geometry import pose_matrix, quat_euler_deg

SCENES_DIR = pathlib.Path(__file__).parent / "scenes"
REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]   # relative spec paths start here, as the README says
PHYSICS = ("none", "static", "tool", "material")
TASKS = ("cutting_avocado", "cutting_vegetable", "pouring_liquid", "rolling_dough", "slicing_pizza")


Vec3 = tuple[float, float, float]
Kind = Literal[tuple(sorted(KINDS)) + ("hand",)]
Role = Literal[ROLES]
Physics = Literal[PHYSICS]
Task = Literal[TASKS]


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    kind: Kind
    role: Role = "other"
    physics: Physics = "none"
    label: str = ""
    pos: Vec3 = (0.0, 0.0, 0.0)
    rpy_deg: Vec3 = (0.0, 0.0, 0.0)
    size: dict[str, Any] = field(default_factory=dict)   # the kind's builder checks these
    color: Vec3 | None = None
    material: dict[str, Any] | None = None   # {preset: name, <field>: value, ...}
    exclude: tuple[str, ...] = ()            # material bodies: objects whose solids stay empty
    fills: str | None = None                 # liquids: the container whose cavity they fill (pose = its pose)
    friction: float = 0.5
    grasps: str | None = None                # hands: the object held; it moves with it
    closure: float = 1.0                     # hands: finger closure in the final grasp
    approach: Vec3 = (0.0, 0.0, 0.1)         # hands: start offset (world) before reaching the grasp

    def __post_init__(self):
        if self.physics == "material" and not (self.material and "preset" in self.material):
            raise ValueError("material: a material body needs {preset: <name>, ...}")

    @property
    def quat(self) -> np.ndarray:
        return quat_euler_deg(self.rpy_deg)

    @property
    def pose(self) -> np.ndarray:
        return pose_matrix(self.pos, self.quat)


@dataclass(frozen=True)
class CameraSpec:
    eye: Vec3
    target: Vec3
    hfov_deg: float | None = None        # None: the render config's
    floor_z: float = -0.75               # height of the floor below the table (m)


@dataclass(frozen=True)
class BoxSpec:
    """Where material may go (the engine adds its walls around it), and how the walls act."""
    lo: Vec3
    hi: Vec3
    damping: float = 0.0
    wall_friction: float = 0.5

    def __post_init__(self):
        if not all(h > l for l, h in zip(self.lo, self.hi)):
            raise ValueError("hi: must exceed lo on every axis")


@dataclass(frozen=True)
class SceneSpec:
    name: str
    task: Task
    objects: tuple[ObjectSpec, ...]
    camera: CameraSpec
    sim_box: BoxSpec
    script: dict[str, Any]                # checked by psag.corpus.scripts.plan (its keys depend on the script)
    success: dict[str, Any]               # checked by psag.corpus.success.evaluate (keys depend on the check)
    prompt: str = ""
    light: Vec3 = (-0.35, 0.45, -1.0)
    source: str = ""
    digest: str = ""                      # content hash of the spec file (part of the cache key)

    def __post_init__(self):
        names = [o.name for o in self.objects]
        if len(set(names)) != len(names):
            raise ValueError(f"object names repeat: {sorted(n for n in set(names) if names.count(n) > 1)}")
        for o in self.objects:
            for ref in (o.grasps, o.fills, *o.exclude):
                if ref is not None and ref not in names:
                    raise ValueError(f"objects.{o.name}: refers to unknown object {ref!r}")
        # a liquid takes the pose of the container it fills
        filled = tuple(dataclasses.replace(o, pos=self.object(o.fills).pos, rpy_deg=self.object(o.fills).rpy_deg)
                       if o.fills is not None else o for o in self.objects)
        object.__setattr__(self, "objects", filled)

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
    """Read and check the spec `scene`; errors name the video, the file and the dotted key."""
    path = resolve_spec_path(scene)
    given = dict(name=path.stem, source=str(path), digest=hashlib.sha256(path.read_bytes()).hexdigest())
    try:
        return load_yaml(path, SceneSpec, given, what="scene spec")
    except ConfigError as exc:
        raise CorpusError(f"{f'video {video!r}: ' if video else ''}scene spec {exc}") from None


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
