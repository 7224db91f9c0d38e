"""The training set: randomised layouts (psag.vision.layout) made concrete and rendered with the
corpus's own object builders and renderer (psag.corpus.objects, psag.corpus.render).

`render_scene(seed, cfg)` gives one image with its metric depth, instance map and the category of
every instance; `build_set` renders many, redrawing any layout that copies a corpus scene (the
refused seeds are recorded). Everything is a pure function of the seeds: the same seeds give the
same arrays.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import open3d as o3d
from tqdm import tqdm

from psag.corpus import meshes as M
from psag.corpus.camera import Camera, intrinsics
from psag.corpus.hand import hand_parts
from psag.corpus.objects import Geometry, build
from psag.corpus.render import Particles, render, rigid_instance
from psag.corpus.scene import SceneSpec
from psag.geometry import look_at, pose_matrix
from psag.vision.config import DatasetConfig
from psag.vision.layout import Layout, Thing, View, draw_layout, near_copy
from psag.vision.nets import CATEGORIES

SKIN = (0.87, 0.68, 0.55)


@dataclass
class Sample:
    rgb: np.ndarray               # (H, W, 3) uint8, as a video frame would be (area-averaged, compressed)
    depth: np.ndarray             # (H, W) float32 m, 0 where no surface
    instance: np.ndarray          # (H, W) int32, 0 = room
    category: np.ndarray          # (H, W) int64 index into CATEGORIES (0 = background)
    K: np.ndarray                 # 3x3 of the (H, W) image
    seed: int


def _hand_mesh(closure: float, grasp_radius: float) -> o3d.geometry.TriangleMesh:
    # as psag.corpus.world.hand_mesh draws it; that module imports the simulator, which rendering needs not
    parts = hand_parts(closure, grasp_radius)
    return M.merge([M.box(parts.palm_half, parts.palm_center)] +
                   [M.capsule_between(p0, p1, 0.0085) for p0, p1 in parts.capsules])


def _room() -> list[tuple[o3d.geometry.TriangleMesh, tuple, str]]:
    # the floor and two walls of psag.corpus.world.room_meshes (floor_z -0.75), so rays end on something
    return [(M.box((3, 3, 0.01), (0, 0, -0.76)), (0.55, 0.55, 0.58), "tiles"),
            (M.box((3, 0.01, 2), (0, 1.2, 1.25)), (0.86, 0.84, 0.78), "wall"),
            (M.box((0.01, 3, 2), (-1.2, 0, 1.25)), (0.8, 0.83, 0.86), "wall")]


def _inside(mesh: o3d.geometry.TriangleMesh, pts: np.ndarray) -> np.ndarray:
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
    return scene.compute_occupancy(o3d.core.Tensor(pts.astype(np.float32)), nsamples=3).numpy() > 0.5


def _lattice(lo, hi, spacing: float, rng) -> np.ndarray:
    axes = [np.arange(lo[a] + spacing / 2, hi[a], spacing) for a in range(3)]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    return g + rng.uniform(-0.2, 0.2, g.shape) * spacing


def _body_particles(g: Geometry, t: Thing, spacing: float, rng) -> tuple[np.ndarray, np.ndarray]:
    """Object-frame particles inside the body's mesh and their colours (as the corpus fills bodies)."""
    bb = g.mesh.get_axis_aligned_bounding_box()
    pts = _lattice(bb.min_bound, bb.max_bound, spacing, rng)
    pts = pts[_inside(g.mesh, pts)]
    col = g.particle_color(pts) if g.particle_color else np.tile(g.color, (len(pts), 1))
    return pts, col


def _cavity_particles(container: Geometry, level: float, spacing: float, rng) -> np.ndarray:
    """Container-frame particles filling the lower `level` of its cavity (box or cylinder)."""
    kind, kw = container.cavity
    c = np.asarray(kw.get("pos", (0, 0, 0)), float)
    if kind == "box":
        h = np.asarray(kw["half_extents"], float) - spacing / 2
        lo, hi = c - h, c + h
        hi[2] = lo[2] + 2 * h[2] * level
        return _lattice(lo, hi, spacing, rng)
    r, hh = float(kw["radius"]) - spacing / 2, float(kw["half_height"]) - spacing / 2
    lo, hi = c - [r, r, hh], c + [r, r, -hh + 2 * hh * level]
    p = _lattice(lo, hi, spacing, rng)
    return p[np.hypot(p[:, 0] - c[0], p[:, 1] - c[1]) < r]


def _rest(t: Thing, verts: np.ndarray, supports: list[tuple[np.ndarray, np.ndarray, float]]) -> None:
    """Put a thing whose height is open (NaN) on the highest support under it."""
    if not np.isnan(t.pose[2, 3]):
        return
    xy = t.pose[:2, 3]
    top = 0.0
    for pose, half, h in supports:
        local = pose[:2, :2].T @ (xy - pose[:2, 3])
        if np.all(np.abs(local) <= half):
            top = max(top, h)
    z_min = float((verts @ t.pose[:3, :3].T)[:, 2].min())
    t.pose[2, 3] = top - z_min + 1e-4


def camera(view: View, width: int, height: int) -> Camera:
    T = look_at(view.eye, view.target)
    c, s = np.cos(np.radians(view.roll_deg)), np.sin(np.radians(view.roll_deg))
    T[:3, :3] = T[:3, :3] @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    return Camera(intrinsics(width, height, view.hfov_deg), width, height, T)


def render_layout(layout: Layout, width: int, height: int, supersample: int = 1) -> list[Sample]:
    """One sample per view of the layout."""
    rng = np.random.default_rng([layout.seed, 2])
    geometry: dict[str, Geometry] = {}
    for i, t in enumerate(layout.things):
        if t.kind != "hand":
            geometry[t.name] = build(t.kind, dict(t.size), np.random.default_rng([layout.seed, 10 + i]))
    supports = [(t.pose, np.asarray(t.size.get("half", (0.45, 0.35)), float), float(t.pose[2, 3]))
                for t in layout.things if t.kind == "board"]
    rigid = [rigid_instance(0, m, c, tex, np.eye(4)) for m, c, tex in _room()]
    pts_all, col_all, id_all = [], [], []
    cats: dict[int, str] = {}
    next_id = 1
    for t in layout.things:
        if t.kind != "hand" and t.fills is None:
            _rest(t, np.asarray(geometry[t.name].mesh.vertices) * [1, 1, t.squash], supports)
    for t in layout.things:               # liquids and pits sit in (or on) what they fill, once it rests
        if t.kind != "hand" and t.fills is not None:
            t.pose = next(x for x in layout.things if x.name == t.fills).pose.copy()
    for t in layout.things:
        if t.kind == "hand":
            if t.fills is not None:        # grasping the tool's handle
                g = geometry[t.fills].grasp
                holder = next(x for x in layout.things if x.name == t.fills)
                t.pose = holder.pose @ pose_matrix(g[0], g[1])
                t.grasp_radius = g[2]
            mesh = _hand_mesh(t.closure, t.grasp_radius)
            skin = np.clip(np.asarray(SKIN) * rng.uniform(0.8, 1.15, 3), 0, 1)
            rigid.append(rigid_instance(next_id, mesh, skin, "skin", t.pose))
            cats[next_id] = "hand"
            next_id += 1
            continue
        g = geometry[t.name]
        if t.kind == "liquid" and t.fills is not None:   # liquid in its container's cavity, maybe pouring out of its lip
            holder = next(x for x in layout.things if x.name == t.fills)
            local = _cavity_particles(geometry[t.fills], float(rng.uniform(0.25, 0.8)), layout.spacing_m, rng)
            world = local @ holder.pose[:3, :3].T + holder.pose[:3, 3]
            if t.stream:
                lip = holder.pose[:3, 3]
                fall = float(max(lip[2] - 0.02, 0.02))
                n = int(fall / (layout.spacing_m * 0.5)) * 3
                s = rng.uniform(0, 1, n)
                stream = lip + np.c_[0.03 * s ** 0.5 * holder.pose[0, 0], 0.03 * s ** 0.5 * holder.pose[1, 0], -fall * s]
                world = np.vstack([world, stream + rng.normal(0, 0.003, (n, 3))])
            base = np.asarray(g.color, float)
            pts_all.append(world)
            col_all.append(np.clip(base * (1 + 0.05 * rng.standard_normal((len(world), 1))), 0, 1))
            id_all.append(np.full(len(world), next_id))
            cats[next_id] = "liquid"
            next_id += 1
            continue
        if not t.particles:
            rigid.append(rigid_instance(next_id, g.mesh, g.color, g.texture, t.pose))
            cats[next_id] = t.kind
            next_id += 1
            continue
        local, col = _body_particles(g, t, layout.spacing_m, rng)
        local = local * [1 / np.sqrt(t.squash), 1 / np.sqrt(t.squash), t.squash]
        ids = np.full(len(local), next_id)
        if t.pieces > 1:                  # cut: pieces along a random horizontal axis, pulled apart
            ang = rng.uniform(0, np.pi)
            axis = np.array([np.cos(ang), np.sin(ang), 0.0])
            proj = local @ axis
            edges = np.quantile(proj, np.linspace(0, 1, t.pieces + 1)[1:-1] + rng.uniform(-0.1, 0.1, t.pieces - 1))
            piece = np.searchsorted(np.sort(edges), proj)
            gap = rng.uniform(0.0, 0.025)
            local = local + (piece - (t.pieces - 1) / 2)[:, None] * gap * axis
            ids = next_id + piece
        world = local @ t.pose[:3, :3].T + t.pose[:3, 3]
        pts_all.append(world)
        col_all.append(col)
        id_all.append(ids)
        for k in np.unique(ids):
            cats[int(k)] = t.kind
        next_id = int(ids.max()) + 1
    particles = None
    if pts_all:
        particles = Particles(np.vstack(pts_all), np.vstack(col_all), np.concatenate(id_all).astype(np.uint16),
                              layout.spacing_m * 0.75)
    lut = np.zeros(next_id, np.int64)
    for k, c in cats.items():
        lut[k] = CATEGORIES.index(c)
    out = []
    o = supersample // 2
    for view in layout.views:
        frame = render(camera(view, width * supersample, height * supersample), rigid, particles, layout.light)
        rgb = cv2.resize(frame.rgb, (width, height), interpolation=cv2.INTER_AREA) if supersample > 1 else frame.rgb
        _, enc = cv2.imencode(".jpg", rgb[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, layout.jpeg_quality])
        rgb = np.ascontiguousarray(cv2.imdecode(enc, cv2.IMREAD_COLOR)[..., ::-1])
        depth = frame.depth[o::supersample, o::supersample].astype(np.float32)
        inst = frame.instance[o::supersample, o::supersample].astype(np.int32)
        out.append(Sample(rgb, depth, inst, lut[inst], intrinsics(width, height, view.hfov_deg), layout.seed))
    return out


def corpus_copy(layout: Layout, refs: dict[str, SceneSpec], cfg: DatasetConfig) -> str | None:
    """The name of the corpus scene `layout` copies, or None."""
    for name, spec in refs.items():
        if near_copy(layout, spec, cfg.near_copy_layout_m, cfg.near_copy_camera_m):
            return name
    return None


def build_set(seeds, cfg: DatasetConfig, refs: dict[str, SceneSpec], desc: str = "vision: render",
              progress: bool = True) -> tuple[list[Sample], list[dict]]:
    """`cfg.views` samples per seed; a layout that copies a corpus scene is refused and its seed skipped
    (the returned list says which, and what it copied)."""
    out, refused = [], []
    for s in tqdm(seeds, desc=desc, disable=not progress, leave=False):
        layout = draw_layout(int(s), cfg.hfov_deg, cfg.views)
        copied = corpus_copy(layout, refs, cfg)
        if copied is not None:
            refused.append({"seed": int(s), "copies": copied})
            continue
        out += render_layout(layout, cfg.width, cfg.height, cfg.supersample)
    return out, refused
