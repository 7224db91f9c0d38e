"""Object kinds: procedural geometry (render mesh + simulation shapes) from a few size parameters.

A kind builder takes its size parameters and a seeded generator and returns a Geometry in the
object's own frame. Supports (table, board) have their origin at the centre of their top face;
tools at the point a script moves (the knife's edge centre, the carton's pouring lip, a roller's
axis centre); food at its centre. Simulation shapes are the engine's primitives, the same solids
the mesh draws, so what is rendered is what is simulated.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import open3d as o3d

from psag.corpus import meshes as M
from psag.geometry import quat, quat_euler_deg

ShapeSpec = tuple[str, dict]          # ("box", {"half_extents": ..., "pos": ..., "quat": ...})


@dataclass
class Geometry:
    mesh: o3d.geometry.TriangleMesh
    shapes: list[ShapeSpec] = field(default_factory=list)
    cavity: ShapeSpec | None = None
    grasp: tuple[tuple, tuple, float] | None = None   # handle frame (pos, quat) and handle radius
    color: tuple[float, float, float] = (0.7, 0.7, 0.7)
    texture: str = "plain"
    # material bodies: colour per particle from its position in the object frame
    particle_color: Callable[[np.ndarray], np.ndarray] | None = None


def _skin_colors(mesh, skin_m: float, skin, flesh, rng, noise: float = 0.04):
    """Particles within skin_m of the surface get the skin colour, the rest the flesh colour."""
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))

    def color(points: np.ndarray) -> np.ndarray:
        d = scene.compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy()
        out = np.where((d < skin_m)[:, None], np.asarray(skin, float), np.asarray(flesh, float))
        return np.clip(out * (1 + noise * rng.standard_normal((len(points), 1))), 0, 1)

    return color


def table(rng, half=(0.45, 0.35), thickness=0.03, leg_height=0.72, color=(0.62, 0.47, 0.33)):
    hx, hy = half
    parts = [M.box((hx, hy, thickness / 2), (0, 0, -thickness / 2))]
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(M.box((0.025, 0.025, leg_height / 2),
                               (sx * (hx - 0.05), sy * (hy - 0.05), -thickness - leg_height / 2)))
    return Geometry(M.merge(parts), [("box", dict(half_extents=(hx, hy, thickness / 2), pos=(0, 0, -thickness / 2)))],
                    color=tuple(color), texture="wood")


def board(rng, half=(0.15, 0.1), thickness=0.015, color=(0.78, 0.6, 0.4)):
    h = (half[0], half[1], thickness / 2)
    return Geometry(M.box(h, (0, 0, -thickness / 2)), [("box", dict(half_extents=h, pos=(0, 0, -thickness / 2)))],
                    color=tuple(color), texture="wood")


def knife(rng, blade_length=0.13, blade_height=0.035, thickness=0.004, handle_length=0.1,
          handle_radius=0.011, color=(0.78, 0.8, 0.83), handle_color=(0.15, 0.12, 0.1)):
    """A blade in the local xz plane: edge along x at z = 0, `thickness` wide, bevelled over its
    lower third to a flat edge 40% as wide (the bevel pushes the material apart as it sinks; the
    flat edge stays wider than the distance field's voxels); handle along +x beyond the blade.
    Only the blade is simulated: the handle never meets the material."""
    L, H, w = blade_length, blade_height, thickness / 2
    blade = M.prism([(-0.4 * w, 0.0), (0.4 * w, 0.0), (w, H / 3), (w, H), (-w, H), (-w, H / 3)], L / 2)
    hz = H - handle_radius
    handle_c = (L / 2 + handle_length / 2, 0, hz)
    handle_q = quat_euler_deg((0, 90, 0))
    mesh = M.merge([blade, _paint(M.capsule(handle_radius, handle_length / 2 - handle_radius, 16, handle_c, handle_q),
                                  handle_color)])
    shapes = [_mesh_shape(blade)]
    # hand frame: x along the handle, palm on top (hand -z = world +z)
    return Geometry(mesh, shapes, grasp=(handle_c, frame_quat((1, 0, 0), (0, 0, -1)), handle_radius),
                    color=tuple(color), texture="metal")


def _mesh_shape(mesh) -> ShapeSpec:
    return ("mesh", dict(vertices=np.asarray(mesh.vertices).copy(), faces=np.asarray(mesh.triangles).copy()))


def _paint(mesh, color):
    mesh.paint_uniform_color(color)
    return mesh


def carton(rng, half=(0.035, 0.035, 0.065), wall=0.004, color=(0.92, 0.92, 0.95)):
    """An open-top carton; origin at the centre of its top rim edge on +x (the pouring lip)."""
    hx, hy, hz = half
    c = (-hx, 0.0, -hz)                           # box centre seen from the lip
    tray = ("tray", dict(half_extents=half, wall=wall, pos=c))
    cavity = ("box", dict(half_extents=(hx - wall, hy - wall, hz - wall / 2), pos=(c[0], 0.0, c[2] + wall / 2)))
    # hand on the carton's -x side, fingers around it: the grasped axis is the carton's vertical axis
    grasp_pos = (c[0], 0.0, c[2])
    return Geometry(M.open_box(half, wall, c), [tray], cavity=cavity,
                    grasp=(grasp_pos, frame_quat((0, 0, 1), (1, 0, 0)), 1.1 * max(hx, hy)),
                    color=tuple(color), texture="carton")


def cup(rng, radius=0.045, half_height=0.05, wall=0.004, color=(0.85, 0.3, 0.25)):
    shape = ("cup", dict(radius=radius, half_height=half_height, wall=wall))
    cavity = ("cylinder", dict(radius=radius - wall, half_height=half_height - wall / 2, pos=(0, 0, wall / 2)))
    return Geometry(M.cup(radius, half_height, wall), [shape], cavity=cavity, color=tuple(color))


def rolling_pin(rng, radius=0.024, half_length=0.11, handle_radius=0.011, handle_length=0.07,
                color=(0.85, 0.7, 0.5)):
    """Roller along local y through the origin, handles beyond both ends."""
    q = quat_euler_deg((90, 0, 0))
    parts = [M.cylinder(radius, half_length, 40, (0, 0, 0), q)]
    for s in (-1, 1):
        parts.append(M.capsule(handle_radius, handle_length / 2 - handle_radius, 16,
                               (0, s * (half_length + handle_length / 2), 0), q))
    shapes = [("cylinder", dict(radius=radius, half_height=half_length, quat=q))]
    grasp = ((0, half_length + handle_length / 2, 0), frame_quat((0, 1, 0), (0, 0, -1)), handle_radius)
    return Geometry(M.merge(parts), shapes, grasp=grasp, color=tuple(color), texture="wood")


def slicer(rng, radius=0.045, thickness=0.004, bevel=0.012, handle_length=0.11, handle_radius=0.011,
           color=(0.8, 0.82, 0.85), handle_color=(0.2, 0.2, 0.22)):
    """A wheel in the local xz plane about the origin, `thickness` wide, its rim bevelled over the
    outer `bevel` to 30% of that (the bevel parts the material sideways), handle rising towards -x."""
    q = quat_euler_deg((90, 0, 0))
    w, r_in = thickness / 2, radius - bevel
    wheel_mesh = M.lathe([(0, -w), (r_in, -w), (radius, -0.3 * w), (radius, 0.3 * w), (r_in, w), (0, w)],
                         48, (0, 0, 0), q)
    ang = np.radians(40.0)
    d = np.array([-np.cos(ang), 0, np.sin(ang)])
    start = d * (radius * 0.3)
    hc = start + d * (radius * 0.7 + handle_length / 2)
    hq = quat_euler_deg((0, -90 + 40, 0))  # capsule axis (local z) along d
    parts = [wheel_mesh, _paint(M.capsule_between(start, start + d * (radius * 0.7), 0.004), color),
             _paint(M.capsule(handle_radius, handle_length / 2 - handle_radius, 16, hc, hq), handle_color)]
    return Geometry(M.merge(parts), [_mesh_shape(wheel_mesh)], grasp=(tuple(hc), frame_quat(d, (0, 0, -1)), handle_radius),
                    color=tuple(color), texture="metal")


def frame_quat(x_axis, z_hint) -> tuple:
    """Quaternion of the frame with x along `x_axis` and z as close to `z_hint` as is orthogonal to it."""
    x = np.asarray(x_axis, float) / np.linalg.norm(x_axis)
    z = np.asarray(z_hint, float) - x * (x @ np.asarray(z_hint, float))
    z /= np.linalg.norm(z)
    return tuple(quat(np.stack([x, np.cross(z, x), z], axis=1)))


def cucumber(rng, length=0.16, radius=0.02, skin=(0.18, 0.42, 0.12), flesh=(0.75, 0.88, 0.55)):
    a = length / 2
    phase = rng.uniform(0, 2 * np.pi, 3)

    def shape(n):
        x = n[:, 0]
        rho = radius * np.sqrt(np.clip(1 - np.abs(x) ** 6, 0, 1)) * (1 + 0.03 * np.sin(9 * x + phase[0]))
        s = np.linalg.norm(n[:, 1:], axis=1) + 1e-12
        return np.stack([a * x, rho * n[:, 1] / s, rho * n[:, 2] / s], axis=1)

    mesh = M.deformed_sphere(shape, 40)
    return Geometry(mesh, color=tuple(skin), particle_color=_skin_colors(mesh, 0.0035, skin, flesh, rng))


def tomato(rng, radius=0.035, skin=(0.8, 0.12, 0.08), flesh=(0.9, 0.35, 0.25)):
    lobes = int(rng.integers(4, 7))

    def shape(n):
        phi = np.arctan2(n[:, 1], n[:, 0])
        r = radius * (1 + 0.04 * np.cos(lobes * phi) * (1 - n[:, 2] ** 2))
        return n * r[:, None] * np.array([1, 1, 0.82])

    mesh = M.deformed_sphere(shape, 36)
    return Geometry(mesh, color=tuple(skin), particle_color=_skin_colors(mesh, 0.003, skin, flesh, rng))


def banana(rng, length=0.17, radius=0.018, bend_deg=40.0, skin=(0.95, 0.82, 0.2), flesh=(0.97, 0.93, 0.75)):
    a = length / 2
    R = length / np.radians(bend_deg)

    def shape(n):
        x = n[:, 0]
        rho = radius * np.sqrt(np.clip(1 - np.abs(x) ** 4, 0, 1))
        s = np.linalg.norm(n[:, 1:], axis=1) + 1e-12
        y, z = rho * n[:, 1] / s, rho * n[:, 2] / s
        th = a * x / R                                  # bend the axis along an arc in the xz plane
        return np.stack([(R - z) * np.sin(th), y, R - (R - z) * np.cos(th)], axis=1)

    mesh = M.deformed_sphere(shape, 40)
    return Geometry(mesh, color=tuple(skin), particle_color=_skin_colors(mesh, 0.003, skin, flesh, rng))


def avocado(rng, length=0.1, radius=0.034, skin=(0.2, 0.28, 0.1), flesh=(0.78, 0.85, 0.38)):
    """Pear-shaped along x, widest at -x; the origin is where the pit sits."""
    a = length / 2

    def shape(n):
        x = n[:, 0]
        rho = radius * (1 - 0.22 * x) * np.sqrt(np.clip(1 - x ** 2, 0, 1))
        s = np.linalg.norm(n[:, 1:], axis=1) + 1e-12
        return np.stack([a * x, rho * n[:, 1] / s, rho * n[:, 2] / s], axis=1)

    mesh = M.deformed_sphere(shape, 40)
    return Geometry(mesh, color=tuple(skin), particle_color=_skin_colors(mesh, 0.0035, skin, flesh, rng, 0.03))


def pit(rng, radius=0.017, axes=None, color=(0.45, 0.28, 0.15)):
    """A sphere of `radius`, or an ellipsoid of semi-axes `axes` (x, y, z): an egg-shaped pit keeps
    the flesh that clings to it from turning round it."""
    if axes is None:
        return Geometry(o3d.geometry.TriangleMesh.create_sphere(radius, 24), [("sphere", dict(radius=radius))],
                        color=tuple(color))
    mesh = M.deformed_sphere(lambda n: n * np.asarray(axes, float), 24)
    return Geometry(mesh, [_mesh_shape(mesh)], color=tuple(color))


def dough(rng, radius=0.045, height=0.045, color=(0.93, 0.85, 0.68)):
    phase = rng.uniform(0, 2 * np.pi, 2)

    def shape(n):
        phi = np.arctan2(n[:, 1], n[:, 0])
        r = radius * (1 + 0.03 * np.sin(3 * phi + phase[0]) + 0.02 * np.sin(5 * phi + phase[1]))
        z = np.sign(n[:, 2]) * np.abs(n[:, 2]) ** 0.7 * height / 2
        return np.stack([n[:, 0] * r, n[:, 1] * r, z], axis=1)

    mesh = M.deformed_sphere(shape, 36)
    base = np.asarray(color, float)
    return Geometry(mesh, color=tuple(color),
                    particle_color=lambda p: np.clip(base * (1 + 0.03 * rng.standard_normal((len(p), 1))), 0, 1))


def pizza(rng, radius=0.09, thickness=0.014, crust=(0.86, 0.66, 0.38), sauce=(0.8, 0.22, 0.1),
          cheese=(0.98, 0.85, 0.45)):
    mesh = M.cylinder(radius, thickness / 2, 64)
    spots = rng.uniform(-radius * 0.7, radius * 0.7, (9, 2))

    def color(p):
        r = np.hypot(p[:, 0], p[:, 1])
        out = np.tile(np.asarray(crust, float), (len(p), 1))
        top = (p[:, 2] > thickness * 0.1) & (r < radius - 0.012)
        near = np.min(np.linalg.norm(p[:, None, :2] - spots[None], axis=2), axis=1)
        out[top] = np.where((near[top] < 0.011)[:, None], np.asarray(sauce), np.asarray(cheese))
        return np.clip(out * (1 + 0.04 * rng.standard_normal((len(p), 1))), 0, 1)

    return Geometry(mesh, color=tuple(crust), particle_color=color)


def liquid(rng, half=(0.028, 0.028, 0.03), level=0.5, color=(0.35, 0.6, 0.95)):
    """A box of liquid; an object that `fills` a container takes the lower `level` of its cavity instead."""
    base = np.asarray(color, float)
    return Geometry(M.box(half), color=tuple(color),
                    particle_color=lambda p: np.clip(base * (1 + 0.05 * rng.standard_normal((len(p), 1))), 0, 1))


def apple(rng, radius=0.035, color=(0.75, 0.1, 0.1)):
    body = M.deformed_sphere(lambda n: n * radius * (1 - 0.12 * n[:, 2:3] ** 8), 24)
    stem = _paint(M.capsule(0.003, 0.008, 8, (0, 0, radius)), (0.3, 0.2, 0.1))
    return Geometry(M.merge([body, stem]), color=tuple(color))


def mug(rng, radius=0.04, half_height=0.045, color=(0.2, 0.4, 0.7)):
    body = M.cup(radius, half_height, 0.005)
    handle = o3d.geometry.TriangleMesh.create_torus(0.025, 0.006, 20, 8)
    handle.rotate(o3d.geometry.get_rotation_matrix_from_xyz((np.pi / 2, 0, 0)), center=(0, 0, 0))
    handle.translate((radius + 0.012, 0, 0))
    return Geometry(M.merge([body, handle]), color=tuple(color))


def bottle(rng, radius=0.03, height=0.2, color=(0.2, 0.55, 0.3)):
    h = height
    prof = [(0, 0), (radius, 0), (radius, 0.6 * h), (0.35 * radius, 0.8 * h), (0.35 * radius, h), (0, h)]
    return Geometry(M.lathe(prof, 32), color=tuple(color), texture="glossy")


KINDS: dict[str, Callable[..., Geometry]] = {
    f.__name__: f for f in (table, board, knife, carton, cup, rolling_pin, slicer, cucumber, tomato, banana,
                            avocado, pit, dough, pizza, liquid, apple, mug, bottle)
}


def build(kind: str, size: dict, rng: np.random.Generator) -> Geometry:
    """The geometry of `kind` with size parameters `size` (a TypeError names an unknown parameter)."""
    if kind not in KINDS:
        raise KeyError(f"unknown object kind {kind!r}; kinds: {sorted(KINDS)} (and 'hand')")
    return KINDS[kind](rng, **size)
