"""Procedural triangle meshes (open3d) that the object kinds are built from.

Every builder returns a legacy open3d TriangleMesh in its own frame. Closed builders (box, lathe of a
closed profile, deformed sphere) give watertight meshes, which particle filling needs.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
import open3d as o3d

from psag.geometry import pose_matrix


def _mesh(vertices: np.ndarray, triangles: np.ndarray) -> o3d.geometry.TriangleMesh:
    m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(np.asarray(vertices, dtype=float)),
                                  o3d.utility.Vector3iVector(np.asarray(triangles, dtype=np.int32)))
    m.compute_vertex_normals()
    return m


def placed(mesh: o3d.geometry.TriangleMesh, pos=(0, 0, 0), quat=(1, 0, 0, 0)) -> o3d.geometry.TriangleMesh:
    out = o3d.geometry.TriangleMesh(mesh)
    out.transform(pose_matrix(pos, quat))
    return out


UNPAINTED = (-1.0, -1.0, -1.0)   # vertex colour meaning "the object's own colour"


def merge(meshes) -> o3d.geometry.TriangleMesh:
    """One mesh of several; if any part is painted, unpainted parts get the UNPAINTED marker colour."""
    meshes = list(meshes)
    painted = any(m.has_vertex_colors() for m in meshes)
    out = o3d.geometry.TriangleMesh()
    for m in meshes:
        m = o3d.geometry.TriangleMesh(m)
        if painted and not m.has_vertex_colors():
            m.vertex_colors = o3d.utility.Vector3dVector(np.tile(UNPAINTED, (len(m.vertices), 1)))
        out += m
    out.compute_vertex_normals()
    return out


def box(half_extents, pos=(0, 0, 0), quat=(1, 0, 0, 0)) -> o3d.geometry.TriangleMesh:
    h = np.asarray(half_extents, dtype=float)
    m = o3d.geometry.TriangleMesh.create_box(*(2 * h))
    m.translate(-h)
    return placed(m, pos, quat)


def lathe(profile_rz, segments: int = 48, pos=(0, 0, 0), quat=(1, 0, 0, 0)) -> o3d.geometry.TriangleMesh:
    """Surface of revolution about local z of a polyline of (r, z) points.

    The polyline runs from the axis (r = 0) back to the axis, so the surface is closed; the two
    end points on the axis become poles.
    """
    prof = np.asarray(profile_rz, dtype=float)
    if prof[0, 0] != 0 or prof[-1, 0] != 0:
        raise ValueError("lathe: the profile must start and end on the axis (r = 0)")
    inner = prof[1:-1]
    n = len(inner)
    ang = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    ring = np.stack([inner[:, None, 0] * np.cos(ang), inner[:, None, 0] * np.sin(ang),
                     np.repeat(inner[:, None, 1], segments, axis=1)], axis=-1).reshape(-1, 3)
    verts = np.vstack([ring, [[0, 0, prof[0, 1]]], [[0, 0, prof[-1, 1]]]])
    top, bot = n * segments, n * segments + 1
    tris = []
    j = np.arange(segments)
    jn = (j + 1) % segments
    tris += list(np.stack([np.full(segments, top), jn, j], axis=1))          # first pole cap
    for i in range(n - 1):
        a, b = i * segments + j, (i + 1) * segments + j
        an, bn = i * segments + jn, (i + 1) * segments + jn
        tris += list(np.stack([a, an, bn], axis=1)) + list(np.stack([a, bn, b], axis=1))
    last = (n - 1) * segments
    tris += list(np.stack([np.full(segments, bot), last + j, last + jn], axis=1))  # last pole cap
    m = _mesh(verts, np.array(tris))
    _orient_outward(m)
    return placed(m, pos, quat)


def _orient_outward(m: o3d.geometry.TriangleMesh) -> None:
    """Flip all triangles if the mesh's signed volume is negative (profile drawn clockwise)."""
    v = np.asarray(m.vertices)
    t = np.asarray(m.triangles)
    vol = np.einsum("ij,ij->i", v[t[:, 0]], np.cross(v[t[:, 1]], v[t[:, 2]])).sum() / 6.0
    if vol < 0:
        m.triangles = o3d.utility.Vector3iVector(t[:, ::-1].copy())
    m.compute_vertex_normals()


def cylinder(radius: float, half_height: float, segments: int = 40, pos=(0, 0, 0), quat=(1, 0, 0, 0)):
    """Closed cylinder about local z."""
    prof = [(0, -half_height), (radius, -half_height), (radius, half_height), (0, half_height)]
    return lathe(prof, segments, pos, quat)


def capsule(radius: float, half_height: float, segments: int = 16, pos=(0, 0, 0), quat=(1, 0, 0, 0)):
    """Closed capsule about local z: a cylinder of half height `half_height` with hemispherical caps."""
    a = np.linspace(-np.pi / 2, 0, 5)
    lower = [(radius * np.cos(t), -half_height + radius * np.sin(t)) for t in a]
    upper = [(radius * np.cos(t), half_height - radius * np.sin(t)) for t in a[::-1]]
    prof = [(0.0, -half_height - radius)] + lower[1:] + upper[:-1] + [(0.0, half_height + radius)]
    return lathe(prof, segments, pos, quat)


def capsule_between(p0, p1, radius: float, segments: int = 12) -> o3d.geometry.TriangleMesh:
    """Capsule whose axis runs from point p0 to point p1."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    length = float(np.linalg.norm(d))
    z = d / length
    x = np.cross(z, [1.0, 0, 0]) if abs(z[0]) < 0.9 else np.cross(z, [0, 1.0, 0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    T[:3, 3] = (p0 + p1) / 2
    m = capsule(radius, length / 2, segments)
    m.transform(T)
    return m


def deformed_sphere(shape: Callable[[np.ndarray], np.ndarray], resolution: int = 30) -> o3d.geometry.TriangleMesh:
    """A watertight sphere mesh whose unit-sphere vertices n are moved to shape(n) (an (N,3) map)."""
    m = o3d.geometry.TriangleMesh.create_sphere(1.0, resolution)
    n = np.asarray(m.vertices)
    m.vertices = o3d.utility.Vector3dVector(shape(n / np.linalg.norm(n, axis=1, keepdims=True)))
    _orient_outward(m)
    return m


def open_box(half_extents, wall: float, pos=(0, 0, 0), quat=(1, 0, 0, 0)) -> o3d.geometry.TriangleMesh:
    """A box open at local +z (tray, carton): a floor and four walls, outer size 2*half_extents."""
    hx, hy, hz = half_extents
    parts = [box((hx, hy, wall / 2), (0, 0, -hz + wall / 2)),
             box((wall / 2, hy, hz), (hx - wall / 2, 0, 0)), box((wall / 2, hy, hz), (-hx + wall / 2, 0, 0)),
             box((hx - wall, wall / 2, hz), (0, hy - wall / 2, 0)), box((hx - wall, wall / 2, hz), (0, -hy + wall / 2, 0))]
    return placed(merge(parts), pos, quat)


def cup(radius: float, half_height: float, wall: float, segments: int = 40, pos=(0, 0, 0), quat=(1, 0, 0, 0)):
    """An open cup about local z (open at +z): outer radius `radius`, outer height 2*half_height."""
    h, r, w = half_height, radius, wall
    prof = [(0, -h), (r, -h), (r, h), (r - w, h), (r - w, -h + w), (0, -h + w)]
    # a lathe needs both ends on the axis: the inner floor point closes the profile
    return lathe(prof, segments, pos, quat)


def prism(section_yz, half_length: float, pos=(0, 0, 0), quat=(1, 0, 0, 0)) -> o3d.geometry.TriangleMesh:
    """A closed prism along local x of a convex polygon section (y, z) given counter-clockwise."""
    sec = np.asarray(section_yz, dtype=float)
    n = len(sec)
    verts = np.vstack([np.c_[np.full(n, -half_length), sec], np.c_[np.full(n, half_length), sec]])
    tris = []
    for i in range(n):
        j = (i + 1) % n
        tris += [(i, j, n + j), (i, n + j, n + i)]
    tris += [(0, k + 1, k) for k in range(1, n - 1)] + [(n, n + k, n + k + 1) for k in range(1, n - 1)]
    m = _mesh(verts, np.array(tris))
    _orient_outward(m)
    return placed(m, pos, quat)
