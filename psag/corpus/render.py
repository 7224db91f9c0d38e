"""Rendering: rigid meshes through open3d's RaycastingScene, particles as z-buffered sphere splats.

Both give per-pixel metric depth (z along the optical axis), an instance id and a normal; the nearer
wins per pixel. Shading is Lambert under one directional light plus ambient, with a highlight on
metal, and a procedural texture per rigid object (wood grain, carton print, floor tiles).
Instance id 0 is the room (floor and walls) that closes every ray, so depth is finite everywhere.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from psag.corpus.camera import Camera

AMBIENT = 0.32
DIFFUSE = 0.68


@dataclass
class RigidInstance:
    instance: int                 # mask id
    vertices: np.ndarray          # (V,3) object frame
    triangles: np.ndarray         # (F,3)
    tri_colors: np.ndarray        # (F,3) albedo per triangle
    texture: str
    pose: np.ndarray              # 4x4 world from object


@dataclass
class Particles:
    points: np.ndarray            # (N,3) world
    colors: np.ndarray            # (N,3) albedo
    instance: np.ndarray          # (N,) mask id
    radius: float                 # splat radius (m)


@dataclass
class Frame:
    rgb: np.ndarray               # (H,W,3) uint8
    depth: np.ndarray             # (H,W) float32, m
    instance: np.ndarray          # (H,W) uint16
    normal: np.ndarray            # (H,W,3) float32, world


def rigid_instance(instance: int, mesh: o3d.geometry.TriangleMesh, color, texture: str, pose: np.ndarray) -> RigidInstance:
    v = np.asarray(mesh.vertices, dtype=np.float64)
    t = np.asarray(mesh.triangles, dtype=np.int64)
    base = np.tile(np.asarray(color, float), (len(t), 1))
    if mesh.has_vertex_colors():
        vc = np.asarray(mesh.vertex_colors)[t[:, 0]]
        base = np.where(vc[:, :1] < 0, base, vc)   # UNPAINTED parts take the object's colour
    return RigidInstance(instance, v, t, base, texture, pose)


def camera_rays(cam: Camera) -> np.ndarray:
    """(H,W,6) origins and directions with unit z in the camera, so a ray's t is its depth."""
    u, v = np.meshgrid(np.arange(cam.width) + 0.5, np.arange(cam.height) + 0.5)
    d = np.stack([(u - cam.K[0, 2]) / cam.K[0, 0], (v - cam.K[1, 2]) / cam.K[1, 1], np.ones_like(u)], -1)
    R, o = cam.world_from_camera[:3, :3], cam.world_from_camera[:3, 3]
    dw = d @ R.T
    return np.concatenate([np.broadcast_to(o, dw.shape), dw], -1).astype(np.float32)


def _texture(kind: str, local: np.ndarray) -> np.ndarray:
    """Albedo multiplier (N,) of a procedural texture at object-frame points."""
    x, y, z = local[:, 0], local[:, 1], local[:, 2]
    if kind == "wood":
        grain = np.sin(260 * y + 3 * np.sin(18 * x) + 1.5 * np.sin(7 * x + 40 * y))
        return 0.93 + 0.07 * grain
    if kind == "tiles":
        return np.where(((np.floor(x / 0.25) + np.floor(y / 0.25)) % 2) == 0, 1.0, 0.82)
    if kind == "carton":
        return np.where(np.abs(z + 0.04) < 0.015, 0.55, 1.0)
    if kind == "wall":
        return 0.95 + 0.05 * np.sin(40 * z)
    return np.ones(len(local))


def render(cam: Camera, rigid: list[RigidInstance], particles: Particles | None, light_dir) -> Frame:
    H, W = cam.height, cam.width
    light = -np.asarray(light_dir, float)
    light /= np.linalg.norm(light)
    scene = o3d.t.geometry.RaycastingScene()
    for r in rigid:
        vw = r.vertices @ r.pose[:3, :3].T + r.pose[:3, 3]
        scene.add_triangles(o3d.core.Tensor(vw.astype(np.float32)), o3d.core.Tensor(r.triangles.astype(np.uint32)))
    rays = camera_rays(cam)
    hit = scene.cast_rays(o3d.core.Tensor(rays))
    depth = hit["t_hit"].numpy().astype(np.float32)
    gid = hit["geometry_ids"].numpy()
    prim = hit["primitive_ids"].numpy()
    normal = hit["primitive_normals"].numpy().astype(np.float32)
    missed = ~np.isfinite(depth)
    depth[missed] = np.inf
    inst = np.zeros((H, W), np.uint16)
    albedo = np.zeros((H, W, 3))
    spec = np.zeros((H, W))
    pts = rays[..., :3] + rays[..., 3:] * np.where(missed, 0, depth)[..., None]
    for k, r in enumerate(rigid):
        sel = (gid == k) & ~missed
        if not sel.any():
            continue
        inst[sel] = r.instance
        local = (pts[sel] - r.pose[:3, 3]) @ r.pose[:3, :3]
        albedo[sel] = r.tri_colors[prim[sel]] * _texture(r.texture, local)[:, None]
        spec[sel] = {"metal": 0.55, "glossy": 0.3}.get(r.texture, 0.0)
    if particles is not None and len(particles.points):
        _splat(cam, particles, depth, inst, albedo, normal, spec)
    # normals face the camera (open meshes seen from inside)
    view = rays[..., 3:] / np.linalg.norm(rays[..., 3:], axis=-1, keepdims=True)
    flip = np.sum(normal * view, -1) > 0
    normal[flip] *= -1
    lam = np.clip(normal @ light, 0, 1)
    half = light[None, None] - view
    half /= np.linalg.norm(half, axis=-1, keepdims=True)
    hl = np.clip(np.sum(normal * half, -1), 0, 1) ** 40
    rgb = albedo * (AMBIENT + DIFFUSE * lam)[..., None] + (spec * hl)[..., None]
    rgb[missed & (inst == 0)] = (0.8, 0.82, 0.85)
    depth[~np.isfinite(depth)] = 0.0
    return Frame((np.clip(rgb, 0, 1) * 255).astype(np.uint8), depth, inst, normal)


def _splat(cam: Camera, p: Particles, depth, inst, albedo, normal, spec) -> None:
    """Draw each particle as the front half of a sphere of radius p.radius, nearest wins."""
    H, W = depth.shape
    T = cam.camera_from_world
    pc = p.points @ T[:3, :3].T + T[:3, 3]
    front = pc[:, 2] > 1e-3
    pc, col, ids = pc[front], p.colors[front], p.instance[front]
    z = pc[:, 2]
    f = cam.K[0, 0]
    u = pc[:, 0] / z * f + cam.K[0, 2]
    v = pc[:, 1] / z * cam.K[1, 1] + cam.K[1, 2]
    rp = f * p.radius / z
    reach = int(np.ceil(rp.max())) if len(rp) else 0
    cand_flat, cand_depth, cand_src, cand_n = [], [], [], []
    for du in range(-reach, reach + 1):
        for dv in range(-reach, reach + 1):
            px = np.floor(u).astype(np.int64) + du
            py = np.floor(v).astype(np.int64) + dv
            ex = (px + 0.5 - u) / rp
            ey = (py + 0.5 - v) / rp
            rr = ex * ex + ey * ey
            ok = (rr < 1.0) & (px >= 0) & (px < W) & (py >= 0) & (py < H)
            if not ok.any():
                continue
            nz = np.sqrt(1.0 - rr[ok])
            cand_flat.append(py[ok] * W + px[ok])
            cand_depth.append(z[ok] - p.radius * nz)
            cand_src.append(np.nonzero(ok)[0])
            cand_n.append(np.stack([ex[ok], ey[ok], -nz], -1))
    if not cand_flat:
        return
    flat = np.concatenate(cand_flat)
    dep = np.concatenate(cand_depth)
    src = np.concatenate(cand_src)
    ncam = np.concatenate(cand_n)
    order = np.lexsort((dep, flat))
    flat, dep, src, ncam = flat[order], dep[order], src[order], ncam[order]
    first = np.r_[True, flat[1:] != flat[:-1]]
    flat, dep, src, ncam = flat[first], dep[first], src[first], ncam[first]
    dview, iview, aview = depth.reshape(-1), inst.reshape(-1), albedo.reshape(-1, 3)
    nview, sview = normal.reshape(-1, 3), spec.reshape(-1)
    win = dep < dview[flat]
    flat, dep, src, ncam = flat[win], dep[win], src[win], ncam[win]
    dview[flat] = dep
    iview[flat] = ids[src]
    aview[flat] = col[src]
    nview[flat] = ncam @ cam.world_from_camera[:3, :3].T
    sview[flat] = 0.08
