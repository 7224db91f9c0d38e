"""Pose and shape vocabulary shared by the Drake station and the MPM world (the quaternion
helpers are psag.geometry's).

Shapes use psag.sim's vocabulary (box, sphere, cylinder, capsule, cup, tray) so one
description drives both the rigid bodies in Drake and the colliders in the MPM engine.
"""
from __future__ import annotations

from dataclasses import dataclass, make_dataclass
from typing import Any

import numpy as np

from psag.config import ConfigError, from_mapping
from psag.geometry import quat_wxyz_from_rpy_deg, rotation_from_wxyz, wxyz_from_rotation  # noqa: F401  (one SE(3) module)

SHAPE_KEYS = {
    "box": ("half_extents",),
    "sphere": ("radius",),
    "cylinder": ("radius", "half_height"),
    "capsule": ("radius", "half_height"),
    "cup": ("radius", "half_height", "wall"),
    "tray": ("half_extents", "wall"),
}


Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Pose:
    pos: Vec3 = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)  # w, x, y, z

    @classmethod
    def from_config(cls, data: Any, key: str) -> "Pose":
        """A pose as YAML writes it: {pos, quat (w, x, y, z) or rpy_deg}; null is the identity."""
        return from_mapping(PoseYaml, {} if data is None else data, key).pose()

    def rigid_transform(self):
        from pydrake.math import RigidTransform
        from pydrake.common.eigen_geometry import Quaternion
        return RigidTransform(Quaternion(np.asarray(self.quat)), np.asarray(self.pos))


@dataclass(frozen=True)
class PoseYaml:
    """The YAML form of a Pose (and of a shape's placement in its owner's frame)."""
    pos: Vec3 = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] | None = None
    rpy_deg: Vec3 | None = None

    def __post_init__(self):
        if self.quat is not None and self.rpy_deg is not None:
            raise ValueError("quat: give either quat (w, x, y, z) or rpy_deg, not both")
        if self.quat is not None and abs(np.linalg.norm(self.quat) - 1.0) > 1e-3:
            raise ValueError(f"quat: must be a unit quaternion (w, x, y, z), norm is {np.linalg.norm(self.quat):.4f}")

    def pose(self) -> Pose:
        if self.rpy_deg is not None:
            q = quat_wxyz_from_rpy_deg(self.rpy_deg)
        else:
            q = np.array(self.quat if self.quat is not None else (1.0, 0.0, 0.0, 0.0))
            q = q / np.linalg.norm(q)
        return Pose(self.pos, tuple(float(v) for v in q))


def _positive_dims(self):
    for k in SHAPE_KEYS[self.type]:
        if k != "half_extents" and not getattr(self, k) > 0:
            raise ValueError(f"{k}: must be a positive number, got {getattr(self, k)!r}")
    PoseYaml.__post_init__(self)


# The YAML form of each shape type: `type`, its sizes (SHAPE_KEYS) and its placement.
SHAPE_YAML = {kind: make_dataclass(f"{kind.capitalize()}Yaml", [("type", str)] + [
    (k, Vec3 if k == "half_extents" else float) for k in keys], bases=(PoseYaml,), frozen=True,
    kw_only=True, namespace={"__post_init__": _positive_dims}) for kind, keys in SHAPE_KEYS.items()}


@dataclass(frozen=True)
class ShapeSpec:
    """One primitive in its owner's frame; `dims` holds the sizes named in SHAPE_KEYS."""
    kind: str
    dims: tuple[tuple[str, Any], ...]
    pose: Pose = Pose()

    @classmethod
    def from_config(cls, data: Any, key: str) -> "ShapeSpec":
        """A shape as YAML writes it: {type: <kind>, <its sizes>, pos, quat or rpy_deg}."""
        kind = data.get("type") if isinstance(data, dict) else None
        if kind not in SHAPE_YAML:
            raise ConfigError(f"{key}: shape type must be one of {sorted(SHAPE_KEYS)}, got {kind!r}")
        y = from_mapping(SHAPE_YAML[kind], data, key)
        return ShapeSpec(kind, tuple((k, getattr(y, k)) for k in SHAPE_KEYS[kind]), y.pose())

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


def lowest_z(shapes, X_world_owner: np.ndarray) -> float:
    """The lowest world z of shapes (ShapeSpec, in their owner's frame) with the owner at the 4x4 pose
    X_world_owner: exact for the round shapes about their axis (cylinder, capsule, cup, sphere: the rim
    or cap of the lowest end), a box's or tray's lowest corner."""
    from psag.geometry import pose_matrix
    out = np.inf
    for s in shapes:
        W = np.asarray(X_world_owner, float) @ pose_matrix(s.pose.pos, s.pose.quat)
        if s.kind == "sphere":
            out = min(out, W[2, 3] - s.dim("radius"))
        elif s.kind in ("cylinder", "capsule", "cup"):
            r, h, az = s.dim("radius"), s.dim("half_height"), float(W[2, 2])
            rim = r if s.kind == "capsule" else r * np.sqrt(max(0.0, 1.0 - az * az))
            out = min(out, W[2, 3] - h * abs(az) - rim)
        else:
            e = s.bounding_half_extents()
            out = min(out, W[2, 3] - float(np.abs(W[2, :3]) @ e))
    return float(out)
