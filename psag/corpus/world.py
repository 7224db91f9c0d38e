"""A scene spec made concrete: seeded geometry, the engine's scene, hands and mask ids.

Cutting tools are at least `MIN_BLADE_CELLS` grid cells thick (the engine sees a collider only at
grid nodes, so a thinner blade would slip between them); the mesh is built with that thickness too,
so the rendered blade is the simulated one.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import open3d as o3d

import psag.sim as sim
from psag.corpus import meshes as M
from psag.corpus.config import CorpusConfig
from psag.corpus.errors import CorpusError
from psag.corpus.hand import hand_parts
from psag.corpus.objects import Geometry, build
from psag.corpus.scene import ObjectSpec, SceneSpec, build_objects
from psag.geometry import apply

MIN_BLADE_CELLS = 2.0
MIN_WALL_CELLS = 1.6
# kind: (size parameter, its default, the fewest grid cells it may span)
THIN_PARTS = {"knife": ("thickness", 0.004, MIN_BLADE_CELLS), "slicer": ("thickness", 0.004, MIN_BLADE_CELLS),
              "cup": ("wall", 0.004, MIN_WALL_CELLS), "carton": ("wall", 0.004, MIN_WALL_CELLS)}
WALL_CELLS = sim.WALL_CELLS
ROOM = "room"


@dataclass
class Body:
    name: str
    spec: ObjectSpec
    colors: np.ndarray            # (N,3) albedo per particle
    index: slice                  # its particles in the engine's arrays


@dataclass
class World:
    spec: SceneSpec
    geometry: dict[str, Geometry]                 # rigid objects (not hands), object frame
    sim_scene: sim.Scene
    bodies: dict[str, Body]
    spacing: float                                # particle lattice spacing (m)
    instance_ids: dict[str, int]                  # mask id per object (room = 0)
    hands: list[ObjectSpec] = field(default_factory=list)

    @property
    def dx(self) -> float:
        return self.sim_scene.config.dx


def _shape(spec: tuple[str, dict], dx: float) -> sim.Shape:
    kind, kw = spec
    if kind == "mesh":   # sample a mesh's distance field finer than the grid
        kw = {**kw, "voxel": min(dx / 3, float(np.ptp(kw["vertices"], axis=0).max()) / 48)}
    return getattr(sim.Shape, kind)(**kw)


def _inside_mesh(mesh: o3d.geometry.TriangleMesh, points: np.ndarray) -> np.ndarray:
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
    return scene.compute_occupancy(o3d.core.Tensor(points.astype(np.float32)), nsamples=3).numpy() > 0.5


def build_world(spec: SceneSpec, cfg: CorpusConfig, seed: int, video: str) -> World:
    box = spec.sim_box
    # the spec's box is where material may go; the engine's grid adds its wall layer around it
    if cfg.sim.res <= 2 * WALL_CELLS + 4:
        raise CorpusError(f"video {video!r}: sim.res {cfg.sim.res} leaves no room inside the {WALL_CELLS}-cell walls")
    lo, hi, dx = sim.padded_box(box.lo, box.hi, cfg.sim.res)
    geometry = build_objects(spec, seed)
    for i, o in enumerate(spec.objects):   # thicken blades and walls to what the grid resolves
        thin = THIN_PARTS.get(o.kind)
        if thin is not None:
            key, default, cells = thin
            size = {**o.size, key: max(float(o.size.get(key, default)), cells * dx)}
            geometry[o.name] = build(o.kind, size, np.random.default_rng([seed, i]))
            if o.color is not None:
                geometry[o.name].color = o.color
    for o in spec.objects:                 # liquids fill their container's cavity up to a level
        if o.fills is not None:
            geometry[o.name] = _filling(geometry[o.fills], geometry[o.name], float(o.size.get("level", 0.5)), dx)
    materials = [o for o in spec.objects if o.physics == "material"]
    if not materials:
        raise CorpusError(f"video {video!r}: scene {spec.name!r} has no material body to simulate")
    volume = sum(geometry[o.name].mesh.get_volume() for o in materials)
    spacing = (volume / cfg.sim.particles) ** (1 / 3)
    if spacing > dx:
        raise CorpusError(f"video {video!r}: {cfg.sim.particles} particles give a lattice spacing of "
                          f"{spacing * 1e3:.1f} mm, coarser than the grid cell {dx * 1e3:.1f} mm; raise sim.particles")
    colliders = []
    for o in spec.objects:
        if o.physics in ("static", "tool"):
            g = geometry[o.name] if o.kind != "hand" else None
            shapes = [_shape(s, dx) for s in g.shapes] if g is not None else _hand_shapes(o)
            cavity = _shape(g.cavity, dx) if g is not None and g.cavity is not None else None
            # a holding hand the script moves grips what it holds: the material its palm presses
            # into stays in it (no push-out), so the grid nodes inside carry that material along
            grips = o.kind == "hand" and o.physics == "tool"
            colliders.append(sim.Collider(o.name, shapes, tuple(o.pos), tuple(o.quat), friction=o.friction,
                                          kinematic=o.physics == "tool", cavity=cavity, push_out=not grips))
    sim_bodies, bodies, start = [], {}, 0
    for k, o in enumerate(materials):
        g = geometry[o.name]
        pts, colors = _fill(g, o, spec, geometry, spacing, seed, k)
        if len(pts) == 0:
            raise CorpusError(f"video {video!r}: material body {o.name!r} holds no particle at spacing {spacing:.4f} m")
        mat = _material(o, video)
        sim_bodies.append(sim.ParticleBody(o.name, mat, pts, particle_volume=spacing ** 3))
        bodies[o.name] = Body(o.name, o, colors, slice(start, start + len(pts)))
        start += len(pts)
    # the profile's dt is an upper bound: stiffer materials on finer grids step shorter
    dt = min(cfg.sim.dt, sim.stable_dt(dx, [b.material for b in sim_bodies]))
    config = sim.SimConfig(box_lo=tuple(lo), box_hi=tuple(hi), res=cfg.sim.res, dt=dt, bound=WALL_CELLS,
                           substeps=_substeps(cfg, dt), damping=box.damping,
                           wall_friction=box.wall_friction)
    try:
        scene = sim.Scene(config, sim_bodies, colliders)
    except ValueError as exc:
        raise CorpusError(f"video {video!r}: scene {spec.name!r}: {exc}") from None
    ids = {ROOM: 0}
    for o in spec.objects:
        ids[o.name] = len(ids)
    return World(spec, geometry, scene, bodies, spacing, ids, [o for o in spec.objects if o.kind == "hand"])


def _filling(container: Geometry, liquid: Geometry, level: float, dx: float) -> Geometry:
    """The liquid as the lower `level` of its container's cavity (in the container's frame), kept
    half a cell off the walls."""
    kind, kw = container.cavity
    if kind != "box":
        raise CorpusError(f"a liquid can fill a box cavity only, not a {kind}")
    h = np.asarray(kw["half_extents"], float) - dx / 2
    c = np.asarray(kw.get("pos", (0, 0, 0)), float)
    hz = h[2] * level
    liquid.mesh = M.box((h[0], h[1], hz), (c[0], c[1], c[2] - h[2] + hz))
    return liquid


def _substeps(cfg: CorpusConfig, dt: float) -> int:
    frame = 1.0 / cfg.render.fps / cfg.sim.steps_per_frame
    return max(1, int(np.ceil(frame / dt - 1e-9)))


def _material(o: ObjectSpec, video: str) -> sim.Material:
    kw = dict(o.material)
    preset = kw.pop("preset")
    try:
        return sim.material(preset, **{k: float(v) for k, v in kw.items()})
    except (KeyError, ValueError) as exc:
        raise CorpusError(f"video {video!r}: objects.{o.name}.material: {exc}") from None


def _fill(g: Geometry, o: ObjectSpec, spec: SceneSpec, geometry: dict[str, Geometry], spacing: float,
          seed: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Jittered lattice points inside the body's mesh, minus the solids it excludes (the pit)."""
    bb = g.mesh.get_axis_aligned_bounding_box()
    axes = [np.arange(bb.min_bound[a] + spacing / 2, bb.max_bound[a], spacing) for a in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    grid += np.random.default_rng([seed, 100 + k]).uniform(-0.2, 0.2, grid.shape) * spacing
    local = grid[_inside_mesh(g.mesh, grid)]
    world = apply(o.pose, local)
    for name in o.exclude:
        other = spec.object(name)
        og = geometry[name]
        inv = np.linalg.inv(other.pose)
        keep = ~_inside_mesh(og.mesh, apply(inv, world))
        world, local = world[keep], local[keep]
    return world, g.particle_color(local) if g.particle_color else np.tile(g.color, (len(local), 1))


def _hand_shapes(o: ObjectSpec) -> list[sim.Shape]:
    """A holding hand as a static collider: its palm, which bears on the object (the fingers only
    touch it; each collider shape costs a pass over the grid and the particles every substep)."""
    parts = hand_parts(o.closure, float(o.size.get("grasp_radius", 0.02)))
    return [sim.Shape.box(parts.palm_half, tuple(parts.palm_center))]


def hand_mesh(closure: float, grasp_radius: float) -> o3d.geometry.TriangleMesh:
    parts = hand_parts(closure, grasp_radius)
    meshes = [M.box(parts.palm_half, parts.palm_center)]
    meshes += [M.capsule_between(p0, p1, 0.0085) for p0, p1 in parts.capsules]
    return M.merge(meshes)


def room_meshes(spec: SceneSpec) -> list[tuple[o3d.geometry.TriangleMesh, tuple, str]]:
    """Floor and two walls around the scene, so every camera ray ends on something."""
    floor_z = spec.camera.floor_z
    return [(M.box((3, 3, 0.01), (0, 0, floor_z - 0.01)), (0.55, 0.55, 0.58), "tiles"),
            (M.box((3, 0.01, 2), (0, 1.2, floor_z + 2)), (0.86, 0.84, 0.78), "wall"),
            (M.box((0.01, 3, 2), (-1.2, 0, floor_z + 2)), (0.8, 0.83, 0.86), "wall")]
