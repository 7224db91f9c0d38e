"""Trials: seeded variations of the test scenes, what a real cell varies between runs.

A trial is one test scene with one seed. Its Variation is drawn from
np.random.default_rng([execute.seed, seed]) within execute.variation: a shift of the objects on the
table, a yaw about the object's vertical axis, factors on the material's stiffness and yield
stress, and the seed of the cell's camera mounting and sensor noise. `varied_spec` applies it to the
scene spec; clutter (and what the robot holds) stays where the spec puts it.
"""
from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

import psag.sim as sim
from psag.corpus.scene import SceneSpec, load_spec
from psag.execute.config import ExecuteConfig
from psag.stage import check_id

MOVED_ROLES = ("object", "receptacle")
HELD = ("tool", "hand")          # roles the robot's arms stand for: never moved with the scene


@dataclass(frozen=True)
class Variation:
    shift_m: tuple[float, float]        # (dx, dy) on the table plane [m]
    yaw_deg: float                      # about the object's vertical axis through its position
    material: dict                      # {"E": factor, "yield_stress": factor}
    camera_seed: int                    # the cell's camera mounting and sensor noise


@dataclass(frozen=True)
class Trial:
    id: str
    scene: str
    task: str
    seed: int
    variation: Variation


def draw_variation(cfg: ExecuteConfig, seed: int) -> Variation:
    rng = np.random.default_rng([cfg.seed, seed])
    r = cfg.variation
    dx, dy = rng.uniform(-r.shift_m, r.shift_m, 2)
    yaw = rng.uniform(-r.yaw_deg, r.yaw_deg)
    fe, fy = rng.uniform(*r.E), rng.uniform(*r.yield_stress)
    cam = int(rng.integers(0, 2 ** 31 - 1))
    return Variation((round(float(dx), 6), round(float(dy), 6)), round(float(yaw), 4),
                     {"E": round(float(fe), 6), "yield_stress": round(float(fy), 6)}, cam)


SEEDS_PER_SCENE = 100     # scene k's trials take seeds 100 k, 100 k + 1, ...: each scene its own variations


def trials_of(cfg: ExecuteConfig) -> list[Trial]:
    """The trials of every scene; a scene's seeds follow from its place among the ten test scenes, so
    a trial keeps its id and variation whichever scenes a profile runs."""
    from psag.transfer.config import TEST_SCENES

    if cfg.trials_per_scene > SEEDS_PER_SCENE:
        raise ValueError(f"trials_per_scene: at most {SEEDS_PER_SCENE}, got {cfg.trials_per_scene}")
    out = []
    for scene in cfg.scenes:
        task = load_spec(f"test/{scene}", scene).task
        first = SEEDS_PER_SCENE * TEST_SCENES.index(scene)
        for seed in range(first, first + cfg.trials_per_scene):
            out.append(Trial(check_id(f"{scene}-s{seed}", "trial id"), scene, task, seed, draw_variation(cfg, seed)))
    return out


def moved_objects(spec: SceneSpec) -> list[str]:
    """The objects of interest (object, receptacle) and what goes with them: the solids they hold
    inside (their `exclude`: the pit) and what fills them; never the robot's tools and hands."""
    moved = {o.name for o in spec.objects if o.role in MOVED_ROLES and o.fills is None}
    for o in spec.objects:
        if o.name in moved:
            moved.update(o.exclude)
    moved.update(o.name for o in spec.objects if o.fills in moved)
    held = {o.name for o in spec.objects if o.role in HELD and o.physics == "tool"}
    return [o.name for o in spec.objects if o.name in moved - held]


def pivot(spec: SceneSpec) -> np.ndarray:
    """The vertical axis the yaw turns about: through the (first) object of role `object` that is not
    inside a held container, else the first receptacle."""
    names = moved_objects(spec)
    for role in ("object", "receptacle"):
        for o in spec.objects:
            if o.name in names and o.role == role:
                return np.asarray(o.pos, float)
    raise ValueError(f"scene {spec.name!r}: no object or receptacle to vary")


def varied_material(mat: dict, v: Variation) -> dict:
    """The spec's material with E (a fluid: its viscosity) and a finite yield stress scaled."""
    base = sim.material(mat["preset"], **{k: float(x) for k, x in mat.items() if k != "preset"})
    out = {k: (x if k == "preset" else float(x)) for k, x in mat.items()}
    if base.model == "fluid":
        out["viscosity"] = float(base.viscosity * v.material["E"])
    else:
        out["E"] = float(base.E * v.material["E"])
    if np.isfinite(base.yield_stress):
        out["yield_stress"] = float(base.yield_stress * v.material["yield_stress"])
    return out


def varied_spec(spec: SceneSpec, v: Variation) -> SceneSpec:
    """The scene with its objects of interest moved rigidly (one shift and one yaw about the pivot)
    and the material of its material bodies among them scaled; clutter stays."""
    names = set(moved_objects(spec))
    c = pivot(spec)
    Rz = Rotation.from_euler("z", v.yaw_deg, degrees=True)
    shift = np.array([v.shift_m[0], v.shift_m[1], 0.0])
    objects = []
    for o in spec.objects:
        if o.name in names:
            pos = c + Rz.apply(np.asarray(o.pos, float) - c) + shift
            with warnings.catch_warnings():      # gimbal lock (a hand at pitch -90): the rotation is still exact
                warnings.simplefilter("ignore", UserWarning)
                rpy = (Rz * Rotation.from_euler("xyz", o.rpy_deg, degrees=True)).as_euler("xyz", degrees=True)
            kw = {"pos": tuple(round(float(x), 9) for x in pos), "rpy_deg": tuple(float(x) for x in rpy)}
            if o.physics == "material" and o.material:
                kw["material"] = varied_material(o.material, v)
            o = dataclasses.replace(o, **kw)
        elif o.physics == "material" and o.material:          # a liquid in a held carton: only its material
            o = dataclasses.replace(o, material=varied_material(o.material, v))
        objects.append(o)
    return dataclasses.replace(spec, objects=tuple(objects))


def trial_json(trial: Trial, spec: SceneSpec) -> dict:
    return {"trial": trial.id, "scene": trial.scene, "task": trial.task, "seed": trial.seed,
            "variation": dataclasses.asdict(trial.variation), "spec_digest": spec.digest,
            "moved": moved_objects(spec)}
