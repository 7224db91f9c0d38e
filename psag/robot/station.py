"""Builds the Drake station of a scenario: two Panda arms on a table, each tool welded to the
flange through a force/torque sensor frame, and the task's fixtures.

The weld between flange and tool *is* the sensor: its reaction force (Drake's reaction-forces
port) is what the sensor reads. Collisions are filtered so that only what the IK and the rigid
simulation must keep apart remains: arm vs arm (tools included) and arm vs fixtures.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from psag.robot import panda
from psag.robot.config import RobotConfig
from psag.robot.geometry import Pose, ShapeSpec
from psag.robot.scenario import Scenario, ToolSpec

TOOL_RGBA = (0.75, 0.55, 0.25, 1.0)
FIXTURE_RGBA = (0.55, 0.6, 0.65, 1.0)
SENSOR_RGBA = (0.15, 0.15, 0.15, 1.0)


@dataclass
class ArmHandles:
    name: str
    model: object                 # ModelInstanceIndex of the arm
    tool: ToolSpec | None
    tool_body: object | None      # RigidBody of the tool
    sensor_joint: object | None   # the WeldJoint flange -> tool (its child frame is the sensor frame)
    q0: np.ndarray = field(default_factory=lambda: panda.HOME_Q.copy())


@dataclass
class Station:
    scenario: Scenario
    cfg: RobotConfig
    plant: object
    scene_graph: object
    arms: dict[str, ArmHandles]
    builder: object = None        # the DiagramBuilder holding plant and scene graph

    def arm_of_tool(self, tool: str) -> ArmHandles:
        for a in self.arms.values():
            if a.tool is not None and a.tool.name == tool:
                return a
        raise KeyError(f"no arm holds tool {tool!r}")

    def default_q(self) -> np.ndarray:
        q = np.zeros(self.plant.num_positions())
        for a in self.arms.values():
            self.plant.SetPositionsInArray(a.model, a.q0, q)
        return q


def drake_shapes(spec: ShapeSpec):
    """(X_owner_shape, drake Shape) pairs; cups and trays become a bottom and wall primitives."""
    from pydrake.geometry import Box, Capsule, Cylinder, Sphere
    from pydrake.math import RigidTransform, RotationMatrix

    X = spec.pose.rigid_transform()
    d = dict(spec.dims)
    if spec.kind == "box":
        return [(X, Box(*(2 * np.asarray(d["half_extents"]))))]
    if spec.kind == "sphere":
        return [(X, Sphere(d["radius"]))]
    if spec.kind == "cylinder":
        return [(X, Cylinder(d["radius"], 2 * d["half_height"]))]
    if spec.kind == "capsule":
        return [(X, Capsule(d["radius"], 2 * d["half_height"]))]
    out = []
    if spec.kind == "cup":
        r, h, w = d["radius"], d["half_height"], d["wall"]
        out.append((X @ RigidTransform([0, 0, -h + w / 2]), Cylinder(r, w)))
        n = 12
        chord = 2 * r * np.tan(np.pi / n)
        for i in range(n):
            a = 2 * np.pi * i / n
            Xi = RigidTransform(RotationMatrix.MakeZRotation(a), [(r - w / 2) * np.cos(a), (r - w / 2) * np.sin(a), 0])
            out.append((X @ Xi, Box(w, chord, 2 * h)))
        return out
    hx, hy, hz = d["half_extents"]
    w = d["wall"]
    out.append((X @ RigidTransform([0, 0, -hz + w / 2]), Box(2 * hx, 2 * hy, w)))
    for sx in (-1, 1):
        out.append((X @ RigidTransform([sx * (hx - w / 2), 0, 0]), Box(w, 2 * hy, 2 * hz)))
    for sy in (-1, 1):
        out.append((X @ RigidTransform([0, sy * (hy - w / 2), 0]), Box(2 * hx, w, 2 * hz)))
    return out


def tool_spatial_inertia(tool: ToolSpec):
    """Mass spread over the tool's shapes by bounding-box volume, each a solid box."""
    from pydrake.multibody.tree import SpatialInertia, UnitInertia
    vols = np.array([np.prod(2 * s.bounding_half_extents()) for s in tool.shapes])
    masses = tool.mass * vols / vols.sum()
    M = SpatialInertia.Zero()
    for s, m in zip(tool.shapes, masses):
        he = 2 * s.bounding_half_extents()
        Mi = SpatialInertia.SolidBoxWithMass(float(m), *he)
        X = s.pose.rigid_transform()
        M += Mi.ReExpress(X.rotation()).Shift(-X.translation())
    return M


def add_tool(plant, arm_name: str, arm_model, tool: ToolSpec, cfg: RobotConfig, geometry: bool = True):
    """Add the tool body and weld it to the arm's flange through the sensor frame."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.tree import FixedOffsetFrame, WeldJoint
    from pydrake.geometry import Cylinder

    inst = plant.AddModelInstance(f"{arm_name}_{tool.name}")
    body = plant.AddRigidBody(tool.name, inst, tool_spatial_inertia(tool))
    flange = plant.GetFrameByName(panda.FLANGE, arm_model)
    t = cfg.sensor_thickness
    F = plant.AddFrame(FixedOffsetFrame(f"{arm_name}_sensor_mount", flange, RigidTransform([0, 0, t])))
    X_tool_sensor = tool.X_sensor_tool.rigid_transform().inverse()
    M = plant.AddFrame(FixedOffsetFrame(f"{arm_name}_ft_sensor", body.body_frame(), X_tool_sensor))
    joint = plant.AddJoint(WeldJoint(f"{arm_name}_ft_sensor_weld", F, M, RigidTransform()))
    if geometry:
        link8 = plant.GetBodyByName(panda.FLANGE, arm_model)
        plant.RegisterVisualGeometry(link8, RigidTransform([0, 0, t / 2]), Cylinder(0.035, t),
                                     f"{arm_name}_sensor_visual", np.array(SENSOR_RGBA))
        for i, s in enumerate(tool.shapes):
            for j, (X, g) in enumerate(drake_shapes(s)):
                plant.RegisterVisualGeometry(body, X, g, f"{tool.name}_v{i}_{j}", np.array(TOOL_RGBA))
                plant.RegisterCollisionGeometry(body, X, g, f"{tool.name}_c{i}_{j}", _friction(tool.friction))
    return body, joint


def _friction(mu: float):
    from pydrake.multibody.plant import CoulombFriction
    return CoulombFriction(mu, mu)


def add_fixture(plant, fx):
    X_WF = fx.pose.rigid_transform()
    for i, s in enumerate(fx.shapes):
        for j, (X, g) in enumerate(drake_shapes(s)):
            plant.RegisterVisualGeometry(plant.world_body(), X_WF @ X, g, f"{fx.name}_v{i}_{j}", np.array(FIXTURE_RGBA))
            plant.RegisterCollisionGeometry(plant.world_body(), X_WF @ X, g, f"{fx.name}_c{i}_{j}", _friction(fx.friction))


def build_station(scenario: Scenario, cfg: RobotConfig, builder=None) -> Station:
    """Add plant + scene graph of the scenario to `builder` (a new one if None); finalized."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph

    builder = builder or DiagramBuilder()
    plant, sg = AddMultibodyPlantSceneGraph(builder, time_step=cfg.plant_dt)
    arms: dict[str, ArmHandles] = {}
    for a in scenario.arms:
        model = panda.add_arm(plant, a.name, a.base.rigid_transform())
        tool = scenario.tool(a.holds) if a.holds else None
        body = joint = None
        if tool is not None:
            body, joint = add_tool(plant, a.name, model, tool, cfg)
        arms[a.name] = ArmHandles(a.name, model, tool, body, joint, np.array(a.q0))
    for fx in scenario.fixtures:
        add_fixture(plant, fx)
    plant.Finalize()
    st = Station(scenario, cfg, plant, sg, arms, builder)
    _filter_collisions(st)
    for a in arms.values():
        plant.SetDefaultPositions(a.model, a.q0)
    return st


def _bodies_geometry_set(plant, bodies):
    return plant.CollectRegisteredGeometries(list(bodies))


def _filter_collisions(st: Station) -> None:
    from pydrake.geometry import CollisionFilterDeclaration
    plant, sg = st.plant, st.scene_graph
    manager = sg.collision_filter_manager()
    world = _bodies_geometry_set(plant, [plant.world_body()])
    for a in st.arms.values():
        bodies = [plant.get_body(i) for i in plant.GetBodyIndices(a.model)]
        tool = [a.tool_body] if a.tool_body is not None else []
        # An arm never collides with itself or its own tool (adjacent convex hulls overlap).
        manager.Apply(CollisionFilterDeclaration().ExcludeWithin(_bodies_geometry_set(plant, bodies + tool)))
        # The base sits on the table; a tool's contact with fixtures happens in the MPM world.
        base = [plant.GetBodyByName(n, a.model) for n in ("panda_link0", "panda_link1")]
        manager.Apply(CollisionFilterDeclaration().ExcludeBetween(_bodies_geometry_set(plant, base + tool), world))


def arm_control_plant(scenario: Scenario, arm_name: str, cfg: RobotConfig):
    """A continuous plant of one arm with its tool welded: the model the arm's controllers use
    (gravity of the tool included, no scene graph)."""
    from pydrake.multibody.plant import MultibodyPlant
    a = scenario.arm(arm_name)
    plant = MultibodyPlant(0.0)
    model = panda.add_arm(plant, a.name, a.base.rigid_transform())
    body = None
    if a.holds:
        body, _ = add_tool(plant, a.name, model, scenario.tool(a.holds), cfg, geometry=False)
    plant.Finalize()
    return plant, model, body
