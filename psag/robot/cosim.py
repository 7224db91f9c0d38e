"""Co-simulation: a Drake LeafSystem wrapping a psag.sim.Simulator (the MPM world).

Every exchange period (robot.control_dt) the system reads the tool bodies' poses and spatial
velocities from the plant, places each MPM tool collider at its body's pose, advances the MPM
world one action step with the body's twist, and stores the wrench the material exerted on each
tool. Its output, a list of ExternallyAppliedSpatialForce, is applied to the tool bodies by the
plant during the next period (explicit coupling: one exchange period of lag). The MPM substeps
per exchange follow from the two time steps: ceil(control_dt / dt_max), dt_max being the smaller
of robot.mpm_dt_max and the CFL limit of the stiffest material at the grid's dx.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from psag.robot.config import RobotConfig


@dataclass
class MpmCoupling:
    """What the MPM world holds: particle bodies, a grid box, the tools and static fixtures that
    take part (by name, from the scenario), and the grid resolution."""
    bodies: list
    box_lo: tuple
    box_hi: tuple
    res: int
    tools: list[str]
    fixtures: list[str] = field(default_factory=list)
    damping: float = 0.0
    device: str = "cpu"
    wall_friction: float = 0.5
    substeps: int | None = None
    dt: float | None = None
    # static psag.sim.Collider obstacles placed as they are (a test scene's board, cup, pit), beside
    # the scenario's fixtures
    static_colliders: list = field(default_factory=list)
    # called after every exchange step as observer(time, simulator, step_result): what the world
    # records of itself (contact, distances, forces on the fixtures) without a Drake output port
    observer: object = None
    # tools free to spin about their axis on the flange (a rolling pin, a pizza wheel): the collider
    # cannot turn, so it meets the material as a free roller does, without friction and without
    # grid nodes stuck to it (psag.sim.Collider.stick off): a roller held still against its turning
    # would drag the dough or the pizza along the board instead of rolling over it
    rollers: list = field(default_factory=list)

    def time_step(self, cfg: RobotConfig) -> tuple[int, float]:
        """(MPM substeps per exchange, MPM dt): robot.mpm_dt_max and the materials' stable step."""
        import psag.sim as sim
        probe = sim.SimConfig(self.box_lo, self.box_hi, self.res, dt=cfg.control_dt, substeps=1)
        substeps = cfg.mpm_substeps_at(sim.stable_dt(probe.dx, [b.material for b in self.bodies]))
        return substeps, cfg.control_dt / substeps

    def sim_config(self, cfg: RobotConfig):
        import psag.sim as sim
        substeps, dt = self.time_step(cfg)
        return sim.SimConfig(self.box_lo, self.box_hi, self.res, dt=dt, substeps=substeps,
                             damping=self.damping, wall_friction=self.wall_friction)

    def min_wall(self) -> float:
        import psag.sim as sim
        return 1.5 * 1.01 * sim.SimConfig(self.box_lo, self.box_hi, self.res).dx

    def colliders(self, scenario, tool_poses: dict):
        """MPM colliders of the tools, placed at tool_poses[name] = (pos, quat w-x-y-z), and of
        the fixtures named in `fixtures` (needs no Drake: the MPM side can run alone, e.g. on GPU)."""
        import psag.sim as sim
        w = self.min_wall()
        out = []
        for name in self.tools:
            tool = scenario.tool(name)
            pos, quat = tool_poses[name]
            roller = name in self.rollers
            out.append(sim.Collider(name, tuple(s.to_sim(w) for s in tool.shapes), tuple(np.asarray(pos, float)),
                                    tuple(np.asarray(quat, float)), friction=0.0 if roller else tool.friction,
                                    kinematic=True, stick=not roller))
        fx = {f.name: f for f in scenario.fixtures}
        for name in self.fixtures:
            if name not in fx:
                raise KeyError(f"MPM world: no fixture {name!r} in scenario {scenario.name} (fixtures: {sorted(fx)})")
            f = fx[name]
            out.append(sim.Collider(name, tuple(s.to_sim(w) for s in f.shapes), f.pose.pos, f.pose.quat,
                                    friction=f.friction, kinematic=False,
                                    cavity=f.cavity.to_sim() if f.cavity else None))
        return out + list(self.static_colliders)

    def make_simulator(self, scenario, cfg: RobotConfig, tool_poses: dict):
        import psag.sim as sim
        colliders = self.colliders(scenario, tool_poses)
        self.carved_bodies = carve(self.bodies, colliders)
        config = self.sim_config(cfg)
        self.substeps, self.dt = config.substeps, config.dt  # what the simulator made here runs at
        scene = sim.Scene(config, bodies=self.carved_bodies, colliders=colliders)
        return sim.Simulator(scene, device=self.device)

    @staticmethod
    def station_tool_poses(station, tools) -> dict:
        """Tool frame poses at the station's start configuration."""
        plant = station.plant
        ctx = plant.CreateDefaultContext()
        plant.SetPositions(ctx, station.default_q())
        out = {}
        for name in tools:
            X = plant.EvalBodyPoseInWorld(ctx, station.arm_of_tool(name).tool_body)
            out[name] = (X.translation(), X.rotation().ToQuaternion().wxyz())
        return out

    def add_to(self, builder, station):
        """Add the MPM world system to the diagram and wire it to the plant; returns the system."""
        simulator = self.make_simulator(station.scenario, station.cfg, self.station_tool_poses(station, self.tools))
        world = builder.AddSystem(make_mpm_world(station, simulator, self.tools, station.cfg.control_dt, self.observer))
        world.set_name("mpm_world")
        plant = station.plant
        builder.Connect(plant.get_body_poses_output_port(), world.GetInputPort("body_poses"))
        builder.Connect(plant.get_body_spatial_velocities_output_port(), world.GetInputPort("body_spatial_velocities"))
        builder.Connect(world.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port())
        return world


def make_mpm_world(station, simulator, tools: list[str], period: float, observer=None):
    from pydrake.common.value import AbstractValue
    from pydrake.math import RigidTransform
    from pydrake.multibody.math import SpatialForce, SpatialVelocity
    from pydrake.multibody.plant import ExternallyAppliedSpatialForce
    from pydrake.systems.framework import BasicVector, LeafSystem

    if abs(simulator.cfg.step_duration - period) > 1e-12:
        raise ValueError(f"MPM action step {simulator.cfg.step_duration} s differs from the exchange period {period} s")
    missing = [t for t in tools if t not in simulator.tool_names]
    if missing:
        raise KeyError(f"MPM world has no tool collider(s) {missing} (tools: {simulator.tool_names})")
    bodies = [station.arm_of_tool(t).tool_body for t in tools]
    body_index = [int(b.index()) for b in bodies]
    order = [simulator.tool_names.index(t) for t in tools]        # our slot -> sim tool row
    col = [simulator.collider_names.index(t) for t in tools]      # our slot -> wrench row
    n = len(tools)

    class MpmWorld(LeafSystem):
        def __init__(self):
            super().__init__()
            self.sim = simulator
            self.tools = list(tools)
            self.poses_in = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
            self.vel_in = self.DeclareAbstractInputPort("body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
            self.xd = self.DeclareDiscreteState(BasicVector(np.zeros(7 * n)))  # wrench (6) + work (1) per tool
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
            ticket = {self.xd_ticket()}
            self.DeclareAbstractOutputPort("spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                           self._forces, ticket)
            self.DeclareVectorOutputPort("engine_wrench", 6 * n,
                                         lambda c, o: o.SetFromVector(self._x(c)[:6 * n]), ticket)

        def tool_slot(self, tool: str) -> int:
            return self.tools.index(tool)

        def _x(self, context):
            return context.get_discrete_state(self.xd).get_value()

        def _update(self, context, discrete_state):
            poses = self.poses_in.Eval(context)
            vels = self.vel_in.Eval(context)
            twists = np.zeros((len(self.sim.tool_names), 6))
            for k in range(n):
                X = poses[body_index[k]]
                self.sim.set_tool_pose(self.tools[k], X.translation(), X.rotation().ToQuaternion().wxyz())
                V = vels[body_index[k]]
                twists[order[k]] = np.concatenate([V.translational(), V.rotational()])
            r = self.sim.step(twists)
            if observer is not None:
                observer(context.get_time() + period, self.sim, r)
            x = np.zeros(7 * n)
            for k in range(n):
                x[6 * k:6 * k + 6] = r.wrench[col[k]]
                x[6 * n + k] = r.work[col[k]]
            discrete_state.set_value(self.xd, x)

        def _forces(self, context, output):
            x = self._x(context)
            out = []
            for k in range(n):
                F = ExternallyAppliedSpatialForce()
                F.body_index = bodies[k].index()
                F.p_BoBq_B = np.zeros(3)       # the collider frame is the tool body frame
                F.F_Bq_W = SpatialForce(x[6 * k + 3:6 * k + 6], x[6 * k:6 * k + 3])
                out.append(F)
            output.set_value(out)

    return MpmWorld()


def scenario_coupling(scenario, res: int = 24, margin: float = 0.04, device: str = "cpu") -> MpmCoupling:
    """The MPM world of a scenario's deformable objects (material presets of psag.sim): a box
    around them whose floor is the table top (z = 0), every held tool, and the fixtures inside
    the box other than the table. Material inside a tool or fixture at the start is carved away."""
    import psag.sim as sim
    if not scenario.objects:
        raise ValueError(f"scenario {scenario.name}: no deformable objects for an MPM world")
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for ob in scenario.objects:
        for s in ob.shapes:
            a, b = s.to_sim().bounds()
            R = _rotation(ob.pose.quat)
            corners = np.array([[x, y, z] for x in (a[0], b[0]) for y in (a[1], b[1]) for z in (a[2], b[2])])
            w = corners @ R.T + np.asarray(ob.pose.pos)
            lo, hi = np.minimum(lo, w.min(0)), np.maximum(hi, w.max(0))
    # The longest side fixes dx: x/y span the objects plus margins, z runs from the table top
    # (the box floor) to the objects' top plus a margin; psag.sim's walls are added outside both.
    span = np.array([hi[0] - lo[0] + 2 * margin, hi[1] - lo[1] + 2 * margin, hi[2] + margin])
    c = 0.5 * (lo + hi)
    lo, hi, dx = sim.padded_box([c[0] - span[0] / 2, c[1] - span[1] / 2, 0.0],
                                [c[0] + span[0] / 2, c[1] + span[1] / 2, span[2]], res)
    box_lo, box_hi = tuple(lo), tuple(hi)
    tools = [a.holds for a in scenario.arms if a.holds]
    fixtures = [f.name for f in scenario.fixtures if f.name != "table" and _intersects(f, lo, hi)]
    bodies = []
    for ob in scenario.objects:
        mat = sim.material(ob.material)
        bodies.append(sim.ParticleBody.fill(ob.name, mat, tuple(s.to_sim() for s in ob.shapes), pos=ob.pose.pos,
                                            quat=ob.pose.quat, spacing=dx / 2))
    return MpmCoupling(bodies, box_lo, box_hi, res, tools=tools, fixtures=fixtures, device=device)


def carve(bodies, colliders):
    """Drop the particles that start inside a collider (a pit inside an avocado, a cup wall)."""
    import psag.sim as sim
    out = []
    for b in bodies:
        keep = np.ones(len(b.points), bool)
        for c in colliders:
            R = _rotation(c.quat)
            local = (b.points - np.asarray(c.pos)) @ R
            for s in c.shapes:
                keep &= s.sdf(local) >= 0.0
        if not keep.any():
            raise ValueError(f"MPM world: every particle of {b.name!r} lies inside a collider")
        out.append(sim.ParticleBody(b.name, b.material, b.points[keep], b.velocity, b.particle_volume))
    return out


def _rotation(quat) -> np.ndarray:
    from psag.robot.geometry import rotation_from_wxyz
    return rotation_from_wxyz(quat).as_matrix()


def _intersects(fixture, lo, hi) -> bool:
    R = _rotation(fixture.pose.quat)
    for s in fixture.shapes:
        a, b = s.to_sim().bounds()
        c = R @ (0.5 * (a + b)) + np.asarray(fixture.pose.pos)
        r = 0.5 * np.linalg.norm(b - a)
        if np.all(c + r > lo) and np.all(c - r < hi):
            return True
    return False
