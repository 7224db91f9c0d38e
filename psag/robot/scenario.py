"""A station described as data: scenarios/<task>.yaml.

Each scenario names two arms (base pose, start configuration, the tool each holds), the tools
(shapes in the tool frame, mass, where the tool frame sits relative to the force/torque sensor),
the table and the task's fixtures (board, cup, ...), and optionally the deformable objects of
the task (material preset and shapes) for the MPM world.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
import yaml

from psag.robot import panda
from psag.robot.geometry import Pose, ShapeSpec

SCENARIO_DIR = os.path.join(os.path.dirname(__file__), "scenarios")


@dataclass(frozen=True)
class ToolSpec:
    name: str
    shapes: tuple[ShapeSpec, ...]
    mass: float
    # Tool frame (= its MPM collider frame) relative to the sensor frame on the flange.
    X_sensor_tool: Pose
    friction: float = 0.5


@dataclass(frozen=True)
class ArmSpec:
    name: str
    base: Pose
    holds: str | None          # the tool on this arm's flange; None: the arm is parked
    q0: tuple[float, ...]
    # World pose of the held tool's frame at q0 (documents q0; a test checks they agree).
    start: Pose | None = None


@dataclass(frozen=True)
class FixtureSpec:
    name: str
    shapes: tuple[ShapeSpec, ...]
    pose: Pose
    friction: float = 0.5
    # Inside of this shape (fixture frame) counts as "inside the container" in the MPM world.
    cavity: ShapeSpec | None = None


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    material: str
    shapes: tuple[ShapeSpec, ...]
    pose: Pose


@dataclass(frozen=True)
class Scenario:
    name: str
    task: str
    arms: tuple[ArmSpec, ArmSpec]
    tools: tuple[ToolSpec, ...]
    fixtures: tuple[FixtureSpec, ...]
    objects: tuple[ObjectSpec, ...]
    description: str = ""

    def arm(self, name: str) -> ArmSpec:
        for a in self.arms:
            if a.name == name:
                return a
        raise KeyError(f"scenario {self.name}: no arm {name!r} (arms: {[a.name for a in self.arms]})")

    def tool(self, name: str) -> ToolSpec:
        for t in self.tools:
            if t.name == name:
                return t
        raise KeyError(f"scenario {self.name}: no tool {name!r} (tools: {[t.name for t in self.tools]})")

    def arm_holding(self, tool: str) -> ArmSpec:
        for a in self.arms:
            if a.holds == tool:
                return a
        raise KeyError(f"scenario {self.name}: no arm holds {tool!r}")


def list_scenarios() -> list[str]:
    return sorted(f[:-5] for f in os.listdir(SCENARIO_DIR) if f.endswith(".yaml"))


def load_scenario(name_or_path: str) -> Scenario:
    path = name_or_path if name_or_path.endswith(".yaml") else os.path.join(SCENARIO_DIR, name_or_path + ".yaml")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"scenario {name_or_path!r}: no file {path} (known: {list_scenarios()})")
    with open(path) as f:
        data = yaml.safe_load(f)
    return parse_scenario(data, where=os.path.basename(path))


def parse_scenario(d: Mapping[str, Any], where: str = "scenario") -> Scenario:
    d = dict(d)
    _only(d, {"name", "task", "description", "arms", "tools", "fixtures", "objects"}, where)
    for k in ("name", "task", "arms", "tools"):
        if k not in d:
            raise ValueError(f"{where}: missing {k!r}")
    tools = tuple(_tool(n, t, f"{where}.tools.{n}") for n, t in d["tools"].items())
    arms = tuple(_arm(n, a, f"{where}.arms.{n}") for n, a in d["arms"].items())
    if len(arms) != 2:
        raise ValueError(f"{where}: a station has two arms, got {len(arms)}")
    names = {t.name for t in tools}
    held = [a.holds for a in arms if a.holds is not None]
    if not held:
        raise ValueError(f"{where}: no arm holds a tool")
    for a in arms:
        if a.holds is not None and a.holds not in names:
            raise ValueError(f"{where}.arms.{a.name}.holds: unknown tool {a.holds!r} (tools: {sorted(names)})")
    if len(set(held)) != len(held):
        raise ValueError(f"{where}: one tool held by two arms ({held})")
    fixtures = tuple(_fixture(n, f, f"{where}.fixtures.{n}") for n, f in (d.get("fixtures") or {}).items())
    objects = tuple(_object(n, o, f"{where}.objects.{n}") for n, o in (d.get("objects") or {}).items())
    all_names = [a.name for a in arms] + [t.name for t in tools] + [f.name for f in fixtures] + [o.name for o in objects]
    dup = sorted({n for n in all_names if all_names.count(n) > 1})
    if dup:
        raise ValueError(f"{where}: names must be unique across arms, tools, fixtures, objects: {dup}")
    return Scenario(str(d["name"]), str(d["task"]), arms, tools, fixtures, objects, str(d.get("description", "")))


def _only(d: Mapping, allowed: set, where: str) -> None:
    unknown = set(d) - allowed
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(allowed)}")


def _shapes(lst, where: str) -> tuple[ShapeSpec, ...]:
    if not isinstance(lst, list) or not lst:
        raise ValueError(f"{where}.shapes must be a non-empty list")
    return tuple(ShapeSpec.parse(s, f"{where}.shapes[{i}]") for i, s in enumerate(lst))


def _tool(name: str, d: Mapping, where: str) -> ToolSpec:
    _only(d, {"shapes", "mass", "mount", "friction"}, where)
    mass = d.get("mass")
    if isinstance(mass, bool) or not isinstance(mass, (int, float)) or mass <= 0:
        raise ValueError(f"{where}.mass must be a positive number [kg], got {mass!r}")
    return ToolSpec(name, _shapes(d.get("shapes"), where), float(mass),
                    Pose.parse(d.get("mount"), f"{where}.mount"), float(d.get("friction", 0.5)))


def _arm(name: str, d: Mapping, where: str) -> ArmSpec:
    _only(d, {"base", "holds", "q0", "start"}, where)
    if "holds" not in d:
        raise ValueError(f"{where}: missing 'holds' (the tool this arm carries, or null)")
    q0 = np.asarray(d.get("q0", panda.HOME_Q), float)
    lo, hi, _, _ = panda.joint_limits()
    if q0.shape != (7,):
        raise ValueError(f"{where}.q0 must have 7 joint angles, got {q0.shape}")
    bad = [panda.JOINTS[i] for i in range(7) if not lo[i] <= q0[i] <= hi[i]]
    if bad:
        raise ValueError(f"{where}.q0 outside the joint limits at {bad}")
    holds = None if d["holds"] is None else str(d["holds"])
    start = Pose.parse(d["start"], f"{where}.start") if d.get("start") else None
    if start is not None and holds is None:
        raise ValueError(f"{where}.start: a parked arm (holds: null) has no tool pose")
    return ArmSpec(name, Pose.parse(d.get("base"), f"{where}.base"), holds, tuple(q0), start)


def _fixture(name: str, d: Mapping, where: str) -> FixtureSpec:
    _only(d, {"shapes", "pose", "friction", "cavity"}, where)
    cav = ShapeSpec.parse(d["cavity"], f"{where}.cavity") if d.get("cavity") else None
    return FixtureSpec(name, _shapes(d.get("shapes"), where), Pose.parse(d.get("pose"), f"{where}.pose"),
                       float(d.get("friction", 0.5)), cav)


def _object(name: str, d: Mapping, where: str) -> ObjectSpec:
    _only(d, {"material", "shapes", "pose"}, where)
    if not isinstance(d.get("material"), str):
        raise ValueError(f"{where}.material must name a psag.sim material preset")
    return ObjectSpec(name, d["material"], _shapes(d.get("shapes"), where), Pose.parse(d.get("pose"), f"{where}.pose"))
