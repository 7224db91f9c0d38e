"""Scene description: simulation box and time step, particle bodies, colliders."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from psag.geometry import quat_to_matrix, unit_quat

from .materials import Material
from .shapes import Shape
from .sizing import WALL_CELLS


@dataclass(frozen=True)
class SimConfig:
    """Dense grid over the box ``[box_lo, box_hi]`` with ``res`` cells along its longest side.

    One action step lasts ``substeps * dt`` seconds; a tool's twist is held for one action step.
    ``damping`` (1/s) scales grid velocities by exp(-damping dt) each substep (quasi-static runs).
    ``wall_friction`` is the Coulomb coefficient of the box walls (the floor included).
    """

    box_lo: tuple[float, float, float] = (0.0, 0.0, 0.0)
    box_hi: tuple[float, float, float] = (0.5, 0.5, 0.5)
    res: int = 48
    dt: float = 2e-4
    substeps: int = 25
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    damping: float = 0.0
    wall_friction: float = 0.5
    bound: int = WALL_CELLS  # cells of the wall layer at each side of the box
    # thickness (in cells) of the layer outside a collider over which its contact fades out;
    # 0 is hard contact, whose response does not depend smoothly on the collider pose
    contact_softness: float = 0.2
    # depth (in cells) inside a collider beyond which grid nodes move with it rigidly
    stick_depth: float = 0.5

    def __post_init__(self) -> None:
        lo, hi = np.asarray(self.box_lo, float), np.asarray(self.box_hi, float)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(hi > lo):
            raise ValueError(f"SimConfig: box_hi {self.box_hi} must exceed box_lo {self.box_lo} on every axis")
        if self.res < 8:
            raise ValueError(f"SimConfig: res must be at least 8 cells, got {self.res}")
        if not (self.dt > 0 and math.isfinite(self.dt)) or self.substeps < 1:
            raise ValueError(f"SimConfig: dt must be positive and substeps >= 1 (dt={self.dt}, substeps={self.substeps})")
        if self.damping < 0 or self.wall_friction < 0 or self.contact_softness < 0:
            raise ValueError("SimConfig: damping, wall_friction and contact_softness must be non-negative")

    @property
    def dx(self) -> float:
        return float(np.max(np.asarray(self.box_hi) - np.asarray(self.box_lo))) / self.res

    @property
    def grid_shape(self) -> tuple[int, int, int]:
        ext = np.asarray(self.box_hi) - np.asarray(self.box_lo)
        return tuple(int(max(8, math.ceil(e / self.dx - 1e-6))) + 1 for e in ext)

    @property
    def step_duration(self) -> float:
        return self.dt * self.substeps


@dataclass(frozen=True, eq=False)
class Collider:
    """A rigid body the material touches, made of one or more shapes in its own frame.

    ``kinematic=True``: a tool driven by one twist per action step (knife, rolling pin, slicer,
    pouring carton, cup). ``kinematic=False``: a static obstacle (table top, board, avocado pit).
    ``cavity``: a shape (collider frame) whose inside counts as inside this container.
    Shells (cup, tray) need walls at least 1.5 grid cells thick, or material leaks through them.
    """

    name: str
    shapes: tuple[Shape, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    friction: float = 0.5
    kinematic: bool = True
    cavity: Shape | None = None
    # return particles that end a substep inside the collider to its surface: needed for solids
    # thinner than about two cells (blades, wheels); it makes losses only piecewise smooth
    push_out: bool = True
    # grid nodes deeper than SimConfig.stick_depth inside move rigidly with the collider: this keeps
    # material out of thin walls and concave corners (containers), but drags what slides along a
    # thin tool; a blade that parts material usually wants stick=False and push_out=True
    stick: bool = True

    def __post_init__(self) -> None:
        shapes = tuple(self.shapes) if not isinstance(self.shapes, Shape) else (self.shapes,)
        if not shapes:
            raise ValueError(f"collider {self.name!r}: needs at least one shape")
        object.__setattr__(self, "shapes", shapes)
        object.__setattr__(self, "quat", unit_quat(self.quat))
        object.__setattr__(self, "pos", tuple(float(v) for v in self.pos))
        if self.friction < 0:
            raise ValueError(f"collider {self.name!r}: friction must be non-negative")


@dataclass(frozen=True, eq=False)
class ParticleBody:
    """Material points of one object: positions (N, 3) in metres, a common initial velocity."""

    name: str
    material: Material
    points: np.ndarray = field(repr=False)
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # volume each particle stands for (m^3); None: estimated from the nearest-neighbour spacing
    particle_volume: float | None = None

    def __post_init__(self) -> None:
        pts = np.ascontiguousarray(np.asarray(self.points, dtype=np.float32).reshape(-1, 3))
        if len(pts) == 0:
            raise ValueError(f"particle body {self.name!r}: no particles")
        if not np.all(np.isfinite(pts)):
            raise ValueError(f"particle body {self.name!r}: non-finite particle positions")
        object.__setattr__(self, "points", pts)
        if self.particle_volume is not None and not (self.particle_volume > 0 and math.isfinite(self.particle_volume)):
            raise ValueError(f"particle body {self.name!r}: particle_volume must be positive, got {self.particle_volume}")

    @property
    def mass(self) -> float | None:
        if self.particle_volume is None:
            return None
        return len(self.points) * self.particle_volume * self.material.density

    @staticmethod
    def fill(name: str, material: Material, shapes, pos=(0, 0, 0), quat=(1, 0, 0, 0), spacing: float = 0.005,
             jitter: float = 0.25, seed: int = 0, velocity=(0.0, 0.0, 0.0)) -> "ParticleBody":
        """Particles on a jittered lattice of ``spacing`` inside the union of ``shapes``.

        The shapes are given in the body frame (``pos``, ``quat``); a cup or tray fills its walls.
        Use ``spacing = dx / 2`` for the usual 8 particles per cell.
        """
        shapes = (shapes,) if isinstance(shapes, Shape) else tuple(shapes)
        lo = np.min([s.bounds()[0] for s in shapes], axis=0)
        hi = np.max([s.bounds()[1] for s in shapes], axis=0)
        axes = [np.arange(lo[a] + 0.5 * spacing, hi[a], spacing) for a in range(3)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        rng = np.random.default_rng(seed)
        grid = grid + rng.uniform(-jitter, jitter, grid.shape) * spacing
        inside = np.zeros(len(grid), bool)
        for s in shapes:
            inside |= _points_in_shape(s, grid)
        pts = grid[inside]
        if len(pts) == 0:
            raise ValueError(f"particle body {name!r}: the shapes contain no lattice point at spacing {spacing}")
        R = quat_to_matrix(unit_quat(quat))
        return ParticleBody(name, material, pts @ R.T + np.asarray(pos, float), velocity, spacing ** 3)


def _points_in_shape(shape: Shape, points_body: np.ndarray) -> np.ndarray:
    # Shape.sdf takes points in the frame the shape is placed in (here the body frame)
    return shape.sdf(points_body) < 0.0


@dataclass(frozen=True, eq=False)
class Scene:
    config: SimConfig
    bodies: tuple[ParticleBody, ...]
    colliders: tuple[Collider, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "bodies", tuple(self.bodies))
        object.__setattr__(self, "colliders", tuple(self.colliders))
        names = [b.name for b in self.bodies] + [c.name for c in self.colliders]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"scene: names must be unique, repeated: {dup}")
        if not self.bodies:
            raise ValueError("scene: needs at least one particle body")
        lo = np.asarray(self.config.box_lo) + self.config.bound * self.config.dx
        hi = np.asarray(self.config.box_lo) + (np.asarray(self.config.grid_shape) - 1 - self.config.bound) * self.config.dx
        for b in self.bodies:
            out = np.any((b.points < lo) | (b.points > hi), axis=1)
            if out.any():
                raise ValueError(
                    f"scene: body {b.name!r} has {int(out.sum())} particles outside the simulated box "
                    f"{tuple(np.round(lo, 4))}..{tuple(np.round(hi, 4))} (walls excluded)")

    @property
    def materials(self) -> list[Material]:
        """Distinct materials in body order (identity by name)."""
        seen: dict[str, Material] = {}
        for b in self.bodies:
            seen.setdefault(b.material.name, b.material)
        return list(seen.values())
