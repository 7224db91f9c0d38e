"""The digital twin of a PSAG in the MLS-MPM engine, built from the PSAG alone.

- Material: particles on a jittered lattice inside each deformable root node's retrieved shape
  (the library mesh, its principal axes laid on the node's and its extents stretched to the node's
  size, at the node's pose at the twin's first frame), minus what lies inside a rigid collider.
  The material is the engine preset of the node's category (`PRESETS`), never the scene's.
- Colliders: each rigid node (not the table, whose top is the box floor) with the engine solids of
  its retrieved library shape (blades and container walls thickened to what the grid resolves, as
  the corpus does), stretched per axis to the node's size; a rigid node whose shape has no solid
  is a box of its size, and a hand that touches material a box of half its size (its palm). Actuated nodes (actions.py) are
  kinematic; the rest are static. A hand that moves material grips it (no push-out), as a
  holding hand does in the corpus.
- Box: the material's extent over the video plus a margin, its floor on the table top (z = 0) when
  the material rests within the margin of it; `res` cells along its longest side.
- Time step: the CFL limit of the presets after mass scaling (config.py), at most `dt_max`,
  shortened to a whole number of substeps per action step.
"""
from __future__ import annotations

import json
import math
import pathlib
from dataclasses import dataclass, field, replace

import numpy as np

import psag.sim as sim
from psag.ground.actions import wielders
from psag.ground.config import GroundConfig
from psag.ground.errors import GroundError
from psag.ground.reference import TABLE_CATEGORIES, Psag, Track, quat_wxyz

# node category -> engine preset (psag.sim.MATERIALS)
PRESETS = {"avocado": "avocado_flesh", "pizza": "pizza", "cucumber": "cucumber", "tomato": "tomato",
           "dough": "dough", "liquid": "water", "banana": "banana"}
WALL_CELLS = 3                  # psag.sim.SimConfig.bound
FRICTION = {"tool": 0.3, "static": 0.8, "hand": 2.0}
HAND_PALM = 0.5                 # a hand collider's size, as a share of the extent of its points


@dataclass
class Library:
    """The shape library (data/shapes/<profile>/library.npz): points, categories, seeds, sizes."""
    points: np.ndarray
    categories: list[str]
    seeds: np.ndarray
    sizes: list[dict]

    @classmethod
    def load(cls, shapes_dir: pathlib.Path) -> "Library":
        path = pathlib.Path(shapes_dir) / "library.npz"
        if not path.is_file():
            raise FileNotFoundError(f"shape library {path} not found; run the shapes stage")
        lib = np.load(path)
        return cls(lib["points"].astype(float), [str(c) for c in lib["categories"]], lib["seeds"],
                   [json.loads(str(s)) for s in lib["sizes"]])

    def box_centre(self, index: int, scale: np.ndarray) -> np.ndarray:
        """Centre of a rigid node's box in its frame: the library shape stretched to the node's size
        (as collider_shapes stretches it)."""
        pts = self.points[index]
        c = pts.mean(0)
        s = np.clip(scale / np.maximum(pts.max(0) - pts.min(0), 1e-6), 0.5, 2.0)
        return c + (0.5 * (pts.min(0) + pts.max(0)) - c) * s

    def geometry(self, index: int, thin: tuple[str, float] | None = None):
        """The library instance's geometry (psag.corpus.objects), rebuilt from its seed and size;
        `thin = (size key, least value)` thickens a blade or a wall."""
        from psag.corpus.objects import build
        from psag.shapes.library import CATEGORIES, draw_size

        cat = self.categories[index]
        rng = np.random.default_rng([int(self.seeds[index]), CATEGORIES.index(cat)])
        draw_size(cat, rng)                       # the same draws as the library made, for the same geometry
        size = dict(self.sizes[index])
        if thin is not None:
            key, least = thin
            size[key] = max(float(size.get(key, least)), least)
        return build(cat, size, rng)


@dataclass
class TwinCollider:
    node: str
    kinematic: bool
    collider: sim.Collider


@dataclass
class Twin:
    video: str
    scene: sim.Scene
    t0: float
    bodies: dict[str, str]                    # body name (= node) -> material preset
    colliders: dict[str, TwinCollider]        # node -> collider
    actuated: list[str]                       # nodes, in the engine's tool order
    mass_scale: float
    smoothing: float = 0.0                    # Gaussian sigma (frames) of the reference poses
    notes: list[str] = field(default_factory=list)   # what the twin derived that the PSAG lacks

    @property
    def dx(self) -> float:
        return self.scene.config.dx

    @property
    def summary(self) -> dict:
        c = self.scene.config
        return {"particles": int(sum(len(b.points) for b in self.scene.bodies)), "grid": list(c.grid_shape),
                "dx_m": round(c.dx, 5), "dt_s": c.dt, "substeps_per_action_step": c.substeps,
                "bodies": self.bodies, "colliders": {n: ("kinematic" if t.kinematic else "static")
                                                     for n, t in self.colliders.items()},
                "mass_scale": self.mass_scale, "notes": self.notes}


def preset_of(track: Track, video: str) -> sim.Material:
    name = PRESETS.get(track.category or "")
    if name is None:
        raise GroundError(f"video {video!r}: node {track.node!r} is deformable (category {track.category!r}) but no "
                          f"engine preset is known for that category; known: {sorted(PRESETS)}")
    return sim.MATERIALS[name]


def _principal(points: np.ndarray):
    c = points.mean(0)
    w, V = np.linalg.eigh(np.cov((points - c).T) + 1e-12 * np.eye(3))
    A = V[:, np.argsort(-w)]
    for k in range(3):
        if A[np.argmax(np.abs(A[:, k])), k] < 0:
            A[:, k] *= -1
    if np.linalg.det(A) < 0:
        A[:, 2] *= -1
    local = (points - c) @ A
    return c, A, local.max(0) - local.min(0)


def material_points(track: Track, lib: Library, t0: float, spacing: float, seed: int) -> np.ndarray:
    """World lattice points inside the node's retrieved mesh, laid on the node's pose and size at t0."""
    import open3d as o3d

    T, scale = track.pose_at(t0), track.scale_at(t0)
    mesh = lib.geometry(int(track.shape_index)).mesh
    v = np.asarray(mesh.vertices)
    c, A, ext = _principal(lib.points[int(track.shape_index)])
    s = scale / np.maximum(ext, 1e-6)
    local = ((v - c) @ A) * s                      # the node's frame: its principal axes, its size
    world_v = local @ T[:3, :3].T + T[:3, 3]
    lo, hi = world_v.min(0), world_v.max(0)
    axes = [np.arange(lo[a] + spacing / 2, hi[a], spacing) for a in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    grid += np.random.default_rng(seed).uniform(-0.2, 0.2, grid.shape) * spacing
    m = o3d.t.geometry.TriangleMesh()
    m.vertex.positions = o3d.core.Tensor(world_v.astype(np.float32))
    m.triangle.indices = o3d.core.Tensor(np.asarray(mesh.triangles).astype(np.int32))
    rs = o3d.t.geometry.RaycastingScene()
    rs.add_triangles(m)
    inside = rs.compute_occupancy(o3d.core.Tensor(grid.astype(np.float32)), nsamples=3).numpy() > 0.5
    return grid[inside]


def _mesh_volume(track: Track, lib: Library, t0: float) -> float:
    c, A, ext = _principal(lib.points[int(track.shape_index)])
    mesh = lib.geometry(int(track.shape_index)).mesh
    return abs(mesh.get_volume()) * float(np.prod(track.scale_at(t0) / np.maximum(ext, 1e-6)))


def _scaled_shape(kind: str, kw: dict, s: np.ndarray, c: np.ndarray, dx: float) -> sim.Shape:
    """An engine solid of the library shape (category frame) stretched by `s` about `c`."""
    kw = dict(kw)
    pos = np.asarray(kw.pop("pos", (0, 0, 0)), float)
    quat = tuple(kw.pop("quat", (1, 0, 0, 0)))
    pos = c + (pos - c) * s
    if kind == "mesh":
        v = c + (np.asarray(kw["vertices"], float) - c) * s
        voxel = min(dx / 3, float(np.ptp(v, axis=0).max()) / 48)
        return sim.Shape.mesh(v, kw["faces"], pos=tuple(pos), quat=quat, voxel=voxel)
    from psag.geometry import quat_to_matrix

    sl = np.abs(quat_to_matrix(quat).T) @ s        # the stretch along the solid's own axes
    if kind == "box":
        return sim.Shape.box(np.asarray(kw["half_extents"]) * sl, tuple(pos), quat)
    if kind == "tray":
        return sim.Shape.tray(np.asarray(kw["half_extents"]) * sl, kw["wall"], tuple(pos), quat)
    if kind == "sphere":
        return sim.Shape.sphere(kw["radius"] * float(np.mean(sl)), tuple(pos), quat)
    r = kw["radius"] * float(np.mean(sl[:2]))
    if kind == "cup":
        return sim.Shape.cup(r, kw["half_height"] * sl[2], min(kw["wall"], 0.45 * r), tuple(pos), quat)
    return getattr(sim.Shape, kind)(r, kw["half_height"] * sl[2], tuple(pos), quat)


def collider_shapes(track: Track, lib: Library | None, dx: float, min_cells: float, notes: list[str]):
    """Engine solids (collider frame = node frame) and the cavity of a rigid node."""
    from psag.corpus.world import THIN_PARTS

    scale = track.scale[0]
    if lib is None or track.shape_index is None:
        notes.append(f"{track.node}: no retrieved shape, a box of its size")
        return [sim.Shape.box(np.maximum(scale / 2, min_cells * dx / 2))], None
    idx = int(track.shape_index)
    pts = lib.points[idx]
    ext = pts.max(0) - pts.min(0)
    s = np.clip(scale / np.maximum(ext, 1e-6), 0.5, 2.0)
    thin = THIN_PARTS.get(lib.categories[idx])
    box = [sim.Shape.box(np.maximum(scale / 2, min_cells * dx / 2), tuple((pts.min(0) + pts.max(0)) / 2))], None
    try:
        cells = (min_cells if thin[0] == "thickness" else thin[2]) if thin else 0.0   # blades; walls as the corpus
        g = lib.geometry(idx, (thin[0], cells * dx / float(s.min())) if thin else None)
        c = pts.mean(0)
        if not g.shapes:
            notes.append(f"{track.node}: its shape ({lib.categories[idx]}) has no solid, a box of its size")
            return box
        shapes = [_scaled_shape(k, kw, s, c, dx) for k, kw in g.shapes]
        for sh in shapes:           # the engine's own limit on shells (psag.sim.Simulator)
            wall = {"cup": 2, "tray": 3}.get(sh.kind)
            if wall is not None and sh.params[wall] < 1.5 * dx:
                raise ValueError(f"{sh.kind} wall {sh.params[wall]:.4f} m under 1.5 cells")
        cavity = _scaled_shape(*g.cavity, s, c, dx) if g.cavity is not None else None
        return shapes, cavity
    except (ValueError, RuntimeError) as exc:   # walls thickened past the shape's size at this grid (open3d's
        #                                             meshes refuse a negative inner width): its box
        notes.append(f"{track.node}: its shape ({lib.categories[idx]}) does not resolve at dx = {dx:.4f} m ({exc}), "
                     f"a box of its size")
        return box


def thick_supports(name: str, shapes: list, T: np.ndarray, dx: float, min_cells: float, notes: list[str]) -> list:
    """A still collider's level slab (a box whose thinnest axis is within 30 degrees of vertical)
    thinner than `min_cells` cells is thickened downward to that, its top face kept: the grid
    cannot hold material on a support under about a cell thick (the ci cutting board, 1.7 cm
    at 1.9 cm cells, let the dough sink through it onto the table)."""
    from psag.geometry import quat_to_matrix

    out = []
    for sh in shapes:
        if sh.kind != "box":
            out.append(sh)
            continue
        half = np.asarray(sh.params[:3], float)
        Rs = quat_to_matrix(sh.quat)
        up = (T[:3, :3] @ Rs).T @ np.array([0.0, 0.0, 1.0])      # world z in the box's axes
        a = int(np.argmax(np.abs(up)))
        need = 0.5 * min_cells * dx
        if abs(up[a]) < math.cos(math.radians(30.0)) or half[a] >= need or a != int(np.argmin(half)):
            out.append(sh)
            continue
        grow = need - half[a]
        half[a] = need
        # the centre moves down (world) by `grow`, in the collider frame
        pos = np.asarray(sh.pos, float) - T[:3, :3].T @ np.array([0.0, 0.0, grow])
        out.append(sim.Shape.box(half, tuple(pos), sh.quat))
        notes.append(f"{name}: a support {2 * (need - grow):.4f} m thick, under {min_cells:g} cells: thickened "
                     f"downward to {2 * need:.4f} m, its top kept")
    return out


def material_box(psag: Psag, bodies: list[Track], margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corner of the material's extent over the video (pieces included), with margin."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    names = {b.node for b in bodies}
    for t in psag.tracks.values():
        root = t.node
        while psag.tracks.get(root) is not None and psag.tracks[root].parent:
            root = psag.tracks[root].parent
        if root not in names:
            continue
        half = np.einsum("nij,nj->ni", np.abs(t.T[:, :3, :3]), 0.5 * t.scale)   # its box's world half extents
        lo = np.minimum(lo, (t.T[:, :3, 3] - half).min(0))
        hi = np.maximum(hi, (t.T[:, :3, 3] + half).max(0))
    lo, hi = lo - margin, hi + margin
    return lo, hi


def build_twin(psag: Psag, cfg: GroundConfig, lib: Library | None, actuated: list[str], t0: float,
               sigma_frames: float) -> Twin:
    video = psag.video
    notes: list[str] = []
    tracks = {n: t.smoothed(sigma_frames) for n, t in psag.tracks.items()}
    bodies = [t for t in tracks.values() if t.deformable and t.parent is None]
    if not bodies:
        raise GroundError(f"video {video!r}: the PSAG has no deformable node (no retrieved shape of the categories "
                          f"{sorted(PRESETS)}): nothing for the twin's material")
    if lib is None:
        raise GroundError(f"video {video!r}: the shape library is needed for the material's shapes")
    lo, hi = material_box(psag, bodies, cfg.margin_m)
    if lo[2] < cfg.margin_m:                        # the material's bottom lies within the margin of the table
        lo[2] = 0.0                                 # the table top is the box floor
        notes.append("the table top (z = 0) is the twin's floor")
    else:
        notes.append(f"the material hangs {lo[2]:.3f} m above the table: the box floor is below it, not the table")
    dx = float(np.max(hi - lo)) / (cfg.res - 2 * WALL_CELLS)
    fluid = any(preset_of(b, video).model == "fluid" for b in bodies)
    k = 1.0 if fluid else cfg.mass_scale
    mats = {}
    for b in bodies:
        m = preset_of(b, video)
        if m.model == "fluid" and cfg.fluid_sound_speed > 0:
            m = replace(m, E=min(m.E, m.density * cfg.fluid_sound_speed ** 2))
        elif k != 1.0:
            m = replace(m, density=m.density * k)
        mats[b.node] = m
    notes.append("materials from the node categories through the engine presets: "
                 + ", ".join(f"{n} -> {PRESETS[tracks[n].category]}" for n in mats))
    if k != 1.0:
        notes.append(f"mass scaling x{k:g} (density up, gravity down by that factor: weights and stresses kept)")
    volume = sum(_mesh_volume(b, lib, t0) for b in bodies)
    spacing = min((volume / cfg.particles) ** (1 / 3), 0.7 * dx)
    # --- colliders
    colliders: dict[str, TwinCollider] = {}
    touching = {n for c in psag.contacts for n in (c.src, c.dst)
                if {c.src, c.dst} & {m for m, t in tracks.items() if t.deformable}}
    wield = wielders(psag)
    for n, t in sorted(tracks.items()):
        if t.deformable or (t.category in TABLE_CATEGORIES):
            continue
        if t.is_hand and n not in actuated and (n not in touching or n in wield):
            continue                                # a hand that only holds (or wields) a tool: the tool is what acts
        kin = n in actuated
        T = t.pose_at(t0)
        if t.is_hand:
            # a hand's points span the fingers that wrap what it holds; the palm that bears on it is smaller
            shapes, cavity = [sim.Shape.box(np.maximum(HAND_PALM * t.scale_at(t0) / 2, cfg.min_tool_cells * dx / 2))], None
            notes.append(f"{n}: a hand, a box of {HAND_PALM:g} times its size (its palm)")
        else:
            shapes, cavity = collider_shapes(t, lib, dx, cfg.min_tool_cells, notes)
            if not kin:
                shapes = thick_supports(n, shapes, T, dx, cfg.min_tool_cells, notes)
        kind = "hand" if t.is_hand else ("tool" if kin else "static")
        col = sim.Collider(n, shapes, tuple(T[:3, 3]), tuple(quat_wxyz(T[:3, :3])), friction=FRICTION[kind],
                           kinematic=kin, cavity=cavity, push_out=not (t.is_hand and kin))
        if not _reaches(col, lo, hi, kin):
            continue
        colliders[n] = TwinCollider(n, kin, col)
    missing = [n for n in actuated if n not in colliders]
    if missing:
        raise GroundError(f"video {video!r}: actuated node(s) {missing} never come near the material's box")
    # --- particles
    pts_all, sim_bodies = [], []
    for i, b in enumerate(bodies):
        pts = material_points(b, lib, t0, spacing, cfg.seed + i)
        for c in colliders.values():
            if len(pts):
                pts = pts[_sdf(c.collider, pts) > 0]
        inner_lo = lo + 0.5 * dx
        inner_hi = hi - 0.5 * dx
        pts = pts[np.all((pts > inner_lo) & (pts < inner_hi), axis=1)]
        if len(pts) == 0:     # smaller than the twin resolves, or inside a collider: nothing to simulate
            notes.append(f"{b.node}: its shape holds no particle at spacing {spacing:.4f} m: left out of the twin")
            continue
        sim_bodies.append(sim.ParticleBody(b.node, mats[b.node], pts, particle_volume=spacing ** 3))
        pts_all.append(pts)
    if not sim_bodies:
        raise GroundError(f"video {video!r}: no material node ({', '.join(b.node for b in bodies)}) holds a particle "
                          f"at spacing {spacing:.4f} m")
    bodies = [b for b in bodies if b.node in {sb.name for sb in sim_bodies}]
    substeps = _substeps([mats[b.node] for b in bodies], dx, cfg)
    pad = WALL_CELLS * dx
    config = sim.SimConfig(box_lo=tuple(lo - pad), box_hi=tuple(lo - pad + _box_len(hi - lo, dx)),
                           res=cfg.res, dt=cfg.action_dt / substeps, substeps=substeps,
                           gravity=(0.0, 0.0, -9.81 / k), damping=cfg.damping, bound=WALL_CELLS)
    try:
        scene = sim.Scene(config, sim_bodies, [c.collider for c in colliders.values()])
    except ValueError as exc:
        raise GroundError(f"video {video!r}: the twin's scene: {exc}") from None
    order = [c.name for c in scene.colliders if c.kinematic]
    return Twin(video, scene, t0, {b.node: PRESETS[b.category] for b in bodies}, colliders, order, k, sigma_frames, notes)


def _substeps(materials, dx: float, cfg: GroundConfig) -> int:
    """Substeps per action step: the CFL limit of the fastest wave, at most dt_max."""
    dt = min(cfg.dt_max, cfg.cfl * dx / max(m.wave_speed for m in materials))
    return max(1, math.ceil(cfg.action_dt / dt - 1e-9))


def force_scene(twin: Twin, cfg: GroundConfig) -> sim.Scene | None:
    """The twin's scene at the presets' own density and gravity, at its CFL step, or None where the
    twin has no mass scaling. Mass scaling keeps weights and stresses but multiplies the inertia of
    the material a tool drags along by mass_scale, and with it the inertial part of the tool's force
    (about a third of the knife's peak force in the cutting_vegetable twin); this scene measures
    the forces."""
    k = twin.mass_scale
    if k == 1.0:
        return None
    bodies = tuple(replace(b, material=replace(b.material, density=b.material.density / k))
                   for b in twin.scene.bodies)
    c = twin.scene.config
    substeps = _substeps([b.material for b in bodies], c.dx, cfg)
    config = replace(c, dt=c.step_duration / substeps, substeps=substeps,
                     gravity=tuple(g * k for g in c.gravity))
    return sim.Scene(config, bodies, twin.scene.colliders)


def _box_len(ext: np.ndarray, dx: float) -> np.ndarray:
    """Box side lengths: the extent plus the wall layers, the longest exactly res cells."""
    return ext + 2 * WALL_CELLS * dx


def _sdf(col: sim.Collider, pts: np.ndarray) -> np.ndarray:
    from psag.sim.kernels import eval_shape_sdf

    return np.min([eval_shape_sdf(s, pts.astype(np.float32), col.pos, col.quat) for s in col.shapes], axis=0)


def _reaches(col: sim.Collider, lo: np.ndarray, hi: np.ndarray, kinematic: bool) -> bool:
    """Whether a static collider can touch the box (a kinematic one always may)."""
    if kinematic:
        return True
    from psag.geometry import quat_to_matrix

    R, p = quat_to_matrix(col.quat), np.asarray(col.pos)
    for s in col.shapes:
        a, b = s.bounds()
        c, r = p + R @ (0.5 * (a + b)), 0.5 * float(np.max(b - a)) * math.sqrt(3)
        if np.all(c + r > lo) and np.all(c - r < hi):
            return True
    return False
