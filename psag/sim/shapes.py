"""Collider shapes: primitives with analytic signed distances, and meshes as SDF grids.

A shape lives in its collider's frame (``pos``, ``quat`` w-x-y-z). Distances are evaluated by the
warp functions in ``kernels.py``; ``Shape.sdf`` evaluates them for host-side callers.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# the kernels' ids of the kinds; shapes import the kernels, never the other way round
from psag.geometry import quat_to_matrix, unit_quat

from .kernels import SHAPE_IDS as KINDS
from .kernels import eval_shape_sdf


@dataclass(frozen=True, eq=False)
class Shape:
    kind: str
    params: tuple[float, float, float, float]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    # mesh shapes only: signed distances on a regular grid (z, y, x order is NOT used: index [i, j, k]
    # is x, y, z), its lower corner and spacing, all in the shape frame
    volume: np.ndarray | None = field(default=None, repr=False)
    volume_lo: tuple[float, float, float] = (0.0, 0.0, 0.0)
    voxel: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown shape kind {self.kind!r}; expected one of {sorted(KINDS)}")
        p = np.asarray(self.params, dtype=np.float64)
        if not np.all(np.isfinite(p)):
            raise ValueError(f"{self.kind} shape: non-finite size parameters {tuple(p)}")
        sizes = {"box": 3, "sphere": 1, "cylinder": 2, "capsule": 2, "cup": 3, "tray": 4, "mesh": 0}[self.kind]
        if np.any(p[:sizes] <= 0):
            raise ValueError(f"{self.kind} shape: sizes must be positive, got {tuple(p[:sizes])}")
        if self.kind == "cup" and p[2] >= p[0]:
            raise ValueError(f"cup shape: wall {p[2]} must be thinner than the radius {p[0]}")
        if self.kind == "tray" and p[3] >= min(p[0], p[1]):
            raise ValueError(f"tray shape: wall {p[3]} must be thinner than the half extents {tuple(p[:2])}")
        object.__setattr__(self, "quat", unit_quat(self.quat))
        object.__setattr__(self, "pos", tuple(float(v) for v in self.pos))

    # --- constructors -------------------------------------------------------------------------
    @staticmethod
    def box(half_extents, pos=(0, 0, 0), quat=(1, 0, 0, 0)) -> "Shape":
        hx, hy, hz = (float(v) for v in half_extents)
        return Shape("box", (hx, hy, hz, 0.0), pos, quat)

    @staticmethod
    def sphere(radius, pos=(0, 0, 0), quat=(1, 0, 0, 0)) -> "Shape":
        return Shape("sphere", (float(radius), 0.0, 0.0, 0.0), pos, quat)

    @staticmethod
    def cylinder(radius, half_height, pos=(0, 0, 0), quat=(1, 0, 0, 0)) -> "Shape":
        """Solid cylinder along the local z axis (a rolling pin, a slicer wheel, a vegetable)."""
        return Shape("cylinder", (float(radius), float(half_height), 0.0, 0.0), pos, quat)

    @staticmethod
    def capsule(radius, half_height, pos=(0, 0, 0), quat=(1, 0, 0, 0)) -> "Shape":
        """Capsule along the local z axis; ``half_height`` is that of its straight segment."""
        return Shape("capsule", (float(radius), float(half_height), 0.0, 0.0), pos, quat)

    @staticmethod
    def cup(radius, half_height, wall, pos=(0, 0, 0), quat=(1, 0, 0, 0)) -> "Shape":
        """Cylindrical container, closed at local -z, open at +z, walls ``wall`` thick."""
        return Shape("cup", (float(radius), float(half_height), float(wall), 0.0), pos, quat)

    @staticmethod
    def tray(half_extents, wall, pos=(0, 0, 0), quat=(1, 0, 0, 0)) -> "Shape":
        """Box container open at local +z (a carton with its top open, a holder)."""
        hx, hy, hz = (float(v) for v in half_extents)
        return Shape("tray", (hx, hy, hz, float(wall)), pos, quat)

    @staticmethod
    def mesh(vertices, faces, pos=(0, 0, 0), quat=(1, 0, 0, 0), voxel: float | None = None,
             padding: int = 3) -> "Shape":
        """A watertight triangle mesh, turned into a signed-distance grid with open3d."""
        import open3d as o3d

        v = np.asarray(vertices, dtype=np.float32).reshape(-1, 3)
        f = np.asarray(faces, dtype=np.int32).reshape(-1, 3)
        if len(v) < 4 or len(f) < 4 or not np.all(np.isfinite(v)):
            raise ValueError(f"mesh shape: degenerate mesh ({len(v)} vertices, {len(f)} faces)")
        if f.min() < 0 or f.max() >= len(v):
            raise ValueError("mesh shape: face indices out of range")
        lo, hi = v.min(0), v.max(0)
        extent = float(np.max(hi - lo))
        if extent <= 0:
            raise ValueError("mesh shape: zero extent")
        h = float(voxel) if voxel else extent / 48.0
        lo = lo - padding * h
        n = np.ceil((hi + padding * h - lo) / h).astype(int) + 1
        mesh = o3d.t.geometry.TriangleMesh()
        mesh.vertex.positions = o3d.core.Tensor(v)
        mesh.triangle.indices = o3d.core.Tensor(f)
        if not mesh.to_legacy().is_watertight():
            raise ValueError("mesh shape: the mesh is not watertight, so its inside is undefined")
        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(mesh)
        grid = np.stack(np.meshgrid(*[lo[a] + h * np.arange(n[a]) for a in range(3)], indexing="ij"), -1)
        sdf = scene.compute_signed_distance(o3d.core.Tensor(grid.reshape(-1, 3).astype(np.float32))).numpy()
        return Shape("mesh", (0.0, 0.0, 0.0, 0.0), pos, quat, volume=sdf.reshape(tuple(n)).astype(np.float32),
                     volume_lo=tuple(float(x) for x in lo), voxel=h)

    # --- host-side evaluation -----------------------------------------------------------------
    def sdf(self, points_local) -> np.ndarray:
        """Signed distance of points given in this shape's collider frame (negative inside)."""
        return eval_shape_sdf(self, np.asarray(points_local, dtype=np.float32).reshape(-1, 3))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Conservative axis-aligned bounds in the collider frame."""
        p = np.asarray(self.params)
        if self.kind == "mesh":
            half = 0.5 * np.array(self.volume.shape) * self.voxel
            c = np.asarray(self.volume_lo) + half
            r = np.linalg.norm(half)
        else:
            r = {"box": np.linalg.norm(p[:3]), "sphere": p[0], "cylinder": np.hypot(p[0], p[1]),
                 "capsule": p[0] + p[1], "cup": np.hypot(p[0], p[1]), "tray": np.linalg.norm(p[:3])}[self.kind]
            c = np.zeros(3)
        c = np.asarray(self.pos) + quat_to_matrix(self.quat) @ c
        return c - r, c + r
