"""Pose and shape vocabulary shared by the Drake station and the MPM world (the quaternion
helpers are psag.geometry's).

Shapes use psag.sim's vocabulary (box, sphere, cylinder, capsule, cup, tray) so one
description drives both the rigid bodies in Drake and the colliders in the MPM engine.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from psag.geometry import quat_wxyz_from_rpy_deg, rotation_from_wxyz, wxyz_from_rotation  # noqa: F401  (one SE(3) module)

SHAPE_KEYS = {
    "box": ("half_extents",),
    "sphere": ("radius",),
    "cylinder": ("radius", "half_height"),
    "capsule": ("radius", "half_height"),
    "cup": ("radius", "half_height", "wall"),
    "tray": ("half_extents", "wall"),
}


@dataclass(frozen=True)
class Pose:
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)  # w, x, y, z

    @staticmethod
    def parse(d: Mapping[str, Any] | None, where: str) -> "Pose":
        d = dict(d or {})
        unknown = set(d) - {"pos", "quat", "rpy_deg"}
        if unknown:
            raise ValueError(f"{where}: unknown pose key(s) {sorted(unknown)} (pos, quat or rpy_deg)")
        if "quat" in d and "rpy_deg" in d:
            raise ValueError(f"{where}: give either quat (w, x, y, z) or rpy_deg, not both")
        pos = _vec(d.get("pos", (0, 0, 0)), 3, f"{where}.pos")
        if "rpy_deg" in d:
            q = quat_wxyz_from_rpy_deg(_vec(d["rpy_deg"], 3, f"{where}.rpy_deg"))
        else:
            q = np.array(_vec(d.get("quat", (1, 0, 0, 0)), 4, f"{where}.quat"))
            n = np.linalg.norm(q)
            if abs(n - 1.0) > 1e-3:
                raise ValueError(f"{where}.quat must be a unit quaternion (w, x, y, z), norm is {n:.4f}")
            q = q / n
        return Pose(tuple(pos), tuple(float(v) for v in q))

    def rigid_transform(self):
        from pydrake.math import RigidTransform
        from pydrake.common.eigen_geometry import Quaternion
        return RigidTransform(Quaternion(np.asarray(self.quat)), np.asarray(self.pos))


@dataclass(frozen=True)
class ShapeSpec:
    """One primitive in its owner's frame; `dims` holds the sizes named in SHAPE_KEYS."""
    kind: str
    dims: tuple[tuple[str, Any], ...]
    pose: Pose = Pose()

    @staticmethod
    def parse(d: Mapping[str, Any], where: str) -> "ShapeSpec":
        d = dict(d)
        kind = d.pop("type", None)
        if kind not in SHAPE_KEYS:
            raise ValueError(f"{where}: shape type must be one of {sorted(SHAPE_KEYS)}, got {kind!r}")
        dims = []
        for k in SHAPE_KEYS[kind]:
            if k not in d:
                raise ValueError(f"{where}: {kind} needs {k!r}")
            v = d.pop(k)
            v = tuple(_vec(v, 3, f"{where}.{k}")) if k == "half_extents" else _pos(v, f"{where}.{k}")
            dims.append((k, v))
        pose = Pose.parse({k: d.pop(k) for k in ("pos", "quat", "rpy_deg") if k in d}, where)
        if d:
            raise ValueError(f"{where}: unknown shape key(s) {sorted(d)}")
        return ShapeSpec(kind, tuple(dims), pose)

    def dim(self, key: str):
        return dict(self.dims)[key]

    def bounding_half_extents(self) -> np.ndarray:
        """Half extents of the shape's box in its own frame (for inertia and visuals)."""
        if self.kind in ("box", "tray"):
            return np.array(self.dim("half_extents"))
        r = self.dim("radius")
        if self.kind == "sphere":
            return np.array([r, r, r])
        h = self.dim("half_height") + (r if self.kind == "capsule" else 0.0)
        return np.array([r, r, h])

    def to_sim(self, min_wall: float = 0.0):
        """The psag.sim.Shape of this spec. Cup and tray walls thinner than `min_wall` are
        thickened inward to it (the engine refuses walls under 1.5 cells: material leaks)."""
        import psag.sim as sim
        kw = dict(pos=self.pose.pos, quat=self.pose.quat)
        d = dict(self.dims)
        if "wall" in d:
            d["wall"] = max(d["wall"], min_wall)
        if self.kind == "box":
            return sim.Shape.box(d["half_extents"], **kw)
        if self.kind == "sphere":
            return sim.Shape.sphere(d["radius"], **kw)
        if self.kind == "cylinder":
            return sim.Shape.cylinder(d["radius"], d["half_height"], **kw)
        if self.kind == "capsule":
            return sim.Shape.capsule(d["radius"], d["half_height"], **kw)
        if self.kind == "cup":
            return sim.Shape.cup(d["radius"], d["half_height"], d["wall"], **kw)
        return sim.Shape.tray(d["half_extents"], d["wall"], **kw)


def _vec(v, n: int, where: str) -> list[float]:
    if not isinstance(v, (list, tuple)) or len(v) != n or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        raise ValueError(f"{where} must be a list of {n} numbers, got {v!r}")
    return [float(x) for x in v]


def _pos(v, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
        raise ValueError(f"{where} must be a positive number, got {v!r}")
    return float(v)
