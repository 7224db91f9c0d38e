"""A station described as data: scenarios/<task>.yaml.

Each scenario names two arms (base pose, start configuration, the tool each holds), the tools
(shapes in the tool frame, mass, where the tool frame sits relative to the force/torque sensor),
the table and the task's fixtures (board, cup, ...), and optionally the deformable objects of
the task (material preset and shapes) for the MPM world. The YAML is read through psag.config into
these frozen dataclasses: an unknown key, a wrong type or a missing key names the file and the key.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Mapping

from psag.config import ConfigError, from_mapping, keyed, load_yaml
from psag.robot import panda
from psag.robot.geometry import Pose, ShapeSpec

SCENARIO_DIR = os.path.join(os.path.dirname(__file__), "scenarios")


@dataclass(frozen=True)
class ToolSpec:
    name: str
    shapes: tuple[ShapeSpec, ...]
    mass: float
    # Tool frame (= its MPM collider frame) relative to the sensor frame on the flange.
    mount: Pose = Pose()
    friction: float = 0.5

    def __post_init__(self):
        _some_shapes(self.shapes)
        if not self.mass > 0:
            raise ValueError(f"mass: must be a positive number [kg], got {self.mass!r}")

    @property
    def X_sensor_tool(self) -> Pose:
        return self.mount


@dataclass(frozen=True)
class ArmSpec:
    name: str
    holds: str | None          # the tool on this arm's flange; None: the arm is parked
    base: Pose = Pose()
    q0: tuple[float, ...] = tuple(float(q) for q in panda.HOME_Q)
    # World pose of the held tool's frame at q0 (documents q0; a test checks they agree).
    start: Pose | None = None

    def __post_init__(self):
        if len(self.q0) != 7:
            raise ValueError(f"q0: must have 7 joint angles, got {len(self.q0)}")
        lo, hi, _, _ = panda.joint_limits()
        bad = [panda.JOINTS[i] for i in range(7) if not lo[i] <= self.q0[i] <= hi[i]]
        if bad:
            raise ValueError(f"q0: outside the joint limits at {bad}")
        if self.start is not None and self.holds is None:
            raise ValueError("start: a parked arm (holds: null) has no tool pose")


@dataclass(frozen=True)
class FixtureSpec:
    name: str
    shapes: tuple[ShapeSpec, ...]
    pose: Pose = Pose()
    friction: float = 0.5
    # Inside of this shape (fixture frame) counts as "inside the container" in the MPM world.
    cavity: ShapeSpec | None = None

    def __post_init__(self):
        _some_shapes(self.shapes)


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    material: str              # a psag.sim material preset
    shapes: tuple[ShapeSpec, ...]
    pose: Pose = Pose()

    def __post_init__(self):
        _some_shapes(self.shapes)


def _some_shapes(shapes: tuple) -> None:
    if not shapes:
        raise ValueError("shapes: must be a non-empty list")


@dataclass(frozen=True)
class Scenario:
    name: str
    task: str
    arms: tuple[ArmSpec, ...] = keyed()
    tools: tuple[ToolSpec, ...] = keyed()
    fixtures: tuple[FixtureSpec, ...] = keyed(())
    objects: tuple[ObjectSpec, ...] = keyed(())
    description: str = ""

    def __post_init__(self):
        if len(self.arms) != 2:
            raise ValueError(f"a station has two arms, got {len(self.arms)}")
        names = {t.name for t in self.tools}
        held = [a.holds for a in self.arms if a.holds is not None]
        if not held:
            raise ValueError("no arm holds a tool")
        for a in self.arms:
            if a.holds is not None and a.holds not in names:
                raise ValueError(f"arms.{a.name}.holds: unknown tool {a.holds!r} (tools: {sorted(names)})")
        if len(set(held)) != len(held):
            raise ValueError(f"one tool held by two arms ({held})")
        all_names = [x.name for group in (self.arms, self.tools, self.fixtures, self.objects) for x in group]
        dup = sorted({n for n in all_names if all_names.count(n) > 1})
        if dup:
            raise ValueError(f"names must be unique across arms, tools, fixtures, objects: {dup}")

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
    """The scenario `name_or_path` (a name under scenarios/ or a .yaml path); errors are ConfigErrors
    naming the file and the dotted key."""
    path = name_or_path if name_or_path.endswith(".yaml") else os.path.join(SCENARIO_DIR, name_or_path + ".yaml")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"scenario {name_or_path!r}: no file {path} (known: {list_scenarios()})")
    return load_yaml(path, Scenario, what="scenario")


def parse_scenario(d: Mapping[str, Any], where: str = "scenario") -> Scenario:
    """A scenario from its plain mapping (what load_scenario reads); `where` starts every error."""
    try:
        return from_mapping(Scenario, dict(d), "")
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
