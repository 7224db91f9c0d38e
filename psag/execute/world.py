"""TestWorld: a trial's varied test scene as the MPM world of the robot cell, and what it records.

The scene's table frame sits at transfer.cell.scene_origin in the cell (= the robot station's world);
the spec is moved there and built by the corpus's own builder (psag.corpus.world.build_world) at
the execute's grid and particle budget, with the scene's own materials. What the robot's arms stand
for leaves the scene: its tools and hands that move (the robot's tool colliders come from the
station's scenario); its static objects (board, cup, the avocado's pit, the hand holding it) stay
MPM colliders. A liquid the demonstration's carton held goes into the robot's carton at the
program's first pose, resting on its floor. In Drake the scenario's board and cup are replaced by
the scene's (so the tool meets the same support in both worlds).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

import psag.sim as sim
from psag.corpus.config import CorpusConfig, SimulationConfig
from psag.corpus.scene import SceneSpec
from psag.corpus.world import World, build_world
from psag.execute.config import ExecuteConfig
from psag.geometry import apply, pose_matrix, quat
from psag.robot.cosim import MpmCoupling

DRAKE_FIXTURE_KINDS = ("board", "cup")     # scene objects the tool may press on: rigid in Drake too
SUPPORT_KINDS = ("board", "table")


def cell_from_table(origin) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = np.asarray(origin, float)
    return T


def in_cell(spec: SceneSpec, origin, margin: float) -> SceneSpec:
    """The spec with every pose and its simulation box moved by `origin` (the table frame in the cell);
    the box grown by `margin` sideways and upwards for the varied placement."""
    o = np.asarray(origin, float)
    objects = tuple(dataclasses.replace(ob, pos=tuple(float(x) for x in np.asarray(ob.pos) + o)) for ob in spec.objects)
    lo = np.asarray(spec.sim_box.lo, float) + o - [margin, margin, 0.0]
    hi = np.asarray(spec.sim_box.hi, float) + o + [margin, margin, margin]
    box = dataclasses.replace(spec.sim_box, lo=tuple(lo.tolist()), hi=tuple(hi.tolist()))
    return dataclasses.replace(spec, objects=objects, sim_box=box)


def held_fillings(spec: SceneSpec) -> list[str]:
    """Material bodies filling a container the hand moves (the liquid in the carton)."""
    tools = {o.name for o in spec.objects if o.physics == "tool"}
    return [o.name for o in spec.objects if o.physics == "material" and o.fills in tools]


def free_fillings(spec: SceneSpec, seed: int) -> SceneSpec:
    """The spec with each held filling as a free box of liquid where it stood (the lower `level` of its
    container's cavity, as the corpus fills it, but without the grid's thickening of the container's
    walls) and the held containers taken out: the robot's container takes the liquid."""
    from psag.corpus.scene import build_objects

    fill = set(held_fillings(spec))
    geometry = build_objects(spec, seed)
    out, held = [], set()
    for o in spec.objects:
        if o.name in fill:
            kind, kw = geometry[o.fills].cavity
            if kind != "box":
                raise ValueError(f"scene {spec.name!r}: {o.name} fills a {kind} cavity; a box is needed")
            h, c = np.asarray(kw["half_extents"], float), np.asarray(kw.get("pos", (0, 0, 0)), float)
            hz = h[2] * float(o.size.get("level", 0.5))
            holder = spec.object(o.fills)
            pos = apply(holder.pose, (c + [0.0, 0.0, -h[2] + hz])[None])[0]
            o = dataclasses.replace(o, fills=None, pos=tuple(float(v) for v in pos), rpy_deg=holder.rpy_deg,
                                    size={"half": (float(h[0]), float(h[1]), float(hz))})
            held.add(holder.name)
        out.append(o)
    # the hand that held a container goes with it (the robot holds the container now)
    return dataclasses.replace(spec, objects=tuple(o for o in out if o.name not in held and o.grasps not in held))


@dataclass
class TestWorld:
    spec: SceneSpec                        # varied, in the cell frame
    world: World                           # the corpus builder's world (geometry, scene, bodies)
    bodies: list                           # psag.sim.ParticleBody to simulate
    static: list                           # psag.sim.Collider static obstacles of the scene
    box_lo: tuple
    box_hi: tuple
    res: int
    cell_from_table: np.ndarray
    obstacle: str | None = None            # the collider the tool must not enter (the pit)
    supports: dict = field(default_factory=dict)   # name -> top z (cell) of what carries the material
    moved_filling: dict = field(default_factory=dict)  # facts of a liquid moved into the robot's container

    @property
    def spacing(self) -> float:
        return self.world.spacing

    def coupling(self, tools: list[str], observer=None, device: str = "cpu", rollers=()) -> MpmCoupling:
        box = self.spec.sim_box
        return MpmCoupling(list(self.bodies), self.box_lo, self.box_hi, self.res, tools=list(tools),
                           damping=float(box.damping), wall_friction=float(box.wall_friction),
                           device=device, static_colliders=list(self.static), observer=observer,
                           rollers=list(rollers))


def _tool_bounds(scenario, tool: str, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pts = []
    for s in scenario.tool(tool).shapes:
        a, b = s.to_sim().bounds()
        pts += [apply(X, np.array([[x, y, z] for x in (a[0], b[0]) for y in (a[1], b[1]) for z in (a[2], b[2])]))]
    p = np.concatenate(pts)
    return p.min(0), p.max(0)


def build_test_world(spec: SceneSpec, cfg: ExecuteConfig, origin, seed: int, scenario=None,
                     tool_start: dict | None = None) -> TestWorld:
    """The trial's MPM world. `tool_start` (tool -> 4x4 cell pose at the program's start) places a held
    filling in the robot's tool of `scenario`; the grid then grows, at the scene's cell size, to hold it."""
    cell = in_cell(spec, origin, cfg.sim.margin_m)
    fillings = held_fillings(cell)
    if fillings and (scenario is None or not tool_start):
        raise ValueError(f"scene {spec.name!r}: {fillings} fill a held container; give the robot tool's start pose")
    res = cfg.sim.res_by_task.get(spec.task, cfg.sim.res)
    ccfg = CorpusConfig(sim=SimulationConfig(res=res, particles=cfg.sim.particles, dt=cfg.sim.dt,
                                             device=cfg.sim.device))
    w = build_world(free_fillings(cell, seed) if fillings else cell, ccfg, seed, spec.name)
    sc = w.sim_scene
    lo, hi, res = np.asarray(sc.config.box_lo, float), np.asarray(sc.config.box_hi, float), sc.config.res
    bodies, moved = [], {}
    for b in sc.bodies:
        if b.name in fillings:
            b, moved[b.name] = _into_tool(b, cell, scenario, tool_start, w.spacing)
        bodies.append(b)
    if fillings:      # the grid grows (same cell size) to hold the robot's container where it starts
        dx = sc.config.dx
        for tool, X in tool_start.items():
            a, b = _tool_bounds(scenario, tool, X)
            lo = np.minimum(lo, np.r_[a[:2] - cfg.sim.margin_m, lo[2]])
            hi = np.maximum(hi, b + cfg.sim.margin_m)
        res = int(np.ceil(float(np.max(hi - lo)) / dx - 1e-9))
        k = int(np.argmax(hi - lo))
        hi[k] = lo[k] + res * dx
    static = [c for c in sc.colliders if not c.kinematic]
    avoid = (spec.success or {}).get("avoid") or {}
    obstacle = avoid.get("obstacle") if avoid.get("obstacle") in {c.name for c in static} else None
    z0 = float(np.asarray(origin, float)[2])
    supports = {o.name: float(o.pos[2]) for o in cell.objects if o.kind in SUPPORT_KINDS and o.physics == "static"}
    supports.update({k: float(v) + z0 for k, v in ((spec.success or {}).get("supports") or {}).items()})
    return TestWorld(cell, w, bodies, static, tuple(float(v) for v in lo), tuple(float(v) for v in hi), int(res),
                     cell_from_table(origin), obstacle, supports, moved)


def _into_tool(body, spec: SceneSpec, scenario, tool_start: dict, spacing: float):
    """The filling's particles carried from its container (scene) into the robot's tool at its start
    pose: centred on the tool's axis, resting half a lattice step above the robot container's floor;
    particles outside its inner wall are dropped (the two containers differ)."""
    container = spec.object(spec.object(body.name).fills)   # the liquid's box was built in its frame
    tool = next(iter(tool_start))
    shapes = scenario.tool(tool).shapes
    cup = next((s for s in shapes if s.kind == "cup"), None)
    if cup is None:
        raise ValueError(f"robot tool {tool!r} has no cup shape to hold {body.name!r}")
    r, h, wall = cup.dim("radius"), cup.dim("half_height"), cup.dim("wall")
    local = apply(np.linalg.inv(container.pose), body.points.astype(float))
    local -= [local[:, 0].mean(), local[:, 1].mean(), local[:, 2].min()]
    X_cup = pose_matrix(cup.pose.pos, cup.pose.quat)
    inner = r - wall - spacing / 2
    keep = np.hypot(local[:, 0], local[:, 1]) <= inner
    local[:, 2] += -h + wall + spacing / 2
    pts = apply(tool_start[tool] @ X_cup, local[keep])
    facts = {"into": tool, "particles": int(keep.sum()), "dropped": int((~keep).sum())}
    return sim.ParticleBody(body.name, body.material, pts.astype(np.float32), body.velocity, body.particle_volume), facts


def drake_scenario(scenario, spec_cell: SceneSpec, q0: dict[str, np.ndarray]):
    """The station's scenario for this trial: each arm starting at q0[arm], and the scene's static
    board and cup (at their varied poses) in place of the scenario's."""
    from psag.robot.geometry import Pose
    from psag.robot.scenario import FixtureSpec

    scene_fx = []
    for o in spec_cell.objects:
        if o.kind in DRAKE_FIXTURE_KINDS and o.physics == "static":
            g = spec_cell_geometry(spec_cell, o.name)
            shapes = tuple(_robot_shape(s) for s in g.shapes)
            scene_fx.append(FixtureSpec(o.name, shapes, Pose(tuple(o.pos), tuple(quat(o.pose[:3, :3]))), o.friction))
    replaced = {f.name for f in scene_fx} | {o.kind for o in spec_cell.objects if o.name in {f.name for f in scene_fx}}
    fixtures = tuple(f for f in scenario.fixtures if f.name not in replaced) + tuple(scene_fx)
    arms = tuple(dataclasses.replace(a, q0=tuple(float(v) for v in q0[a.name])) if a.name in q0 else a
                 for a in scenario.arms)
    return dataclasses.replace(scenario, arms=arms, fixtures=fixtures)


def spec_cell_geometry(spec: SceneSpec, name: str):
    from psag.corpus.scene import build_objects
    return build_objects(dataclasses.replace(spec, objects=tuple(o for o in spec.objects if o.name == name)), 0)[name]


def _robot_shape(s):
    from psag.robot.geometry import ShapeSpec
    kind, kw = s
    kw = {k: (list(v) if isinstance(v, (tuple, np.ndarray)) else v) for k, v in kw.items()}
    if "quat" in kw:
        kw["quat"] = [float(x) for x in kw["quat"]]
    return ShapeSpec.from_config({"type": kind, **kw}, f"scene shape {kind}")


def shape_json(s: sim.Shape) -> dict:
    return {"type": s.kind, "params": [float(x) for x in s.params], "pos": [float(x) for x in s.pos],
            "quat": [float(x) for x in s.quat]}


def collider_json(c: sim.Collider, role: str, pos=None, quat_=None) -> dict:
    return {"name": c.name, "role": role, "shapes": [shape_json(s) for s in c.shapes],
            "cavity": shape_json(c.cavity) if c.cavity is not None else None,
            "pos": [float(x) for x in (c.pos if pos is None else pos)],
            "quat": [float(x) for x in (c.quat if quat_ is None else quat_)]}


def world_json(tw: TestWorld, task: str, colliders: list, final_poses: dict) -> dict:
    """world.json of the contract: bodies and their materials, every collider (tools at their final pose)."""
    bodies = []
    for b in tw.bodies:
        o = tw.spec.object(b.name)
        m = b.material
        bodies.append({"name": b.name, "category": o.label or o.kind, "preset": (o.material or {}).get("preset", m.name),
                       "E": float(m.E), "yield_stress": float(m.yield_stress) if np.isfinite(m.yield_stress) else None})
    static = {c.name for c in tw.static}
    out = []
    for c in colliders:
        role = "tool" if c.kinematic else ("obstacle" if c.name == tw.obstacle else
                                           "support" if c.name in tw.supports else "static")
        p, q = final_poses.get(c.name, (None, None))
        out.append(collider_json(c, role, p, q))
    assert static <= {c.name for c in colliders}
    return {"task": task, "bodies": bodies, "colliders": out, "obstacle": tw.obstacle,
            "supports": tw.supports, "cell_from_table": tw.cell_from_table.tolist()}


def thickened_tools(scenario, tools: list[str], dx: float):
    """The scenario with each thin part of the given tools (a blade's box side, a wheel's disc) at least
    psag.corpus.world.MIN_BLADE_CELLS grid cells thick, as the corpus builds its own: the engine sees
    a collider only at grid nodes, and a thinner blade slips between them."""
    from psag.corpus.world import MIN_BLADE_CELLS
    from psag.robot.geometry import ShapeSpec

    half = MIN_BLADE_CELLS * dx / 2
    out = []
    for t in scenario.tools:
        if t.name in tools:
            shapes = []
            for s in t.shapes:
                d = dict(s.dims)
                if s.kind == "box":
                    d["half_extents"] = tuple(max(v, half) if v == min(d["half_extents"]) else v for v in d["half_extents"])
                elif s.kind == "cylinder" and d["half_height"] < d["radius"]:
                    d["half_height"] = max(d["half_height"], half)
                shapes.append(ShapeSpec(s.kind, tuple(d.items()), s.pose))
            t = dataclasses.replace(t, shapes=tuple(shapes))
        out.append(t)
    return dataclasses.replace(scenario, tools=tuple(out))
