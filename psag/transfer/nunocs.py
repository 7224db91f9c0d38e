"""NUNOCS retargeting: a pose trajectory relative to a demonstration object, carried onto a test object.

A canonical frame per object: the origin at its centre of mass (the centre of its box in the
object's frame, which for the category shapes of this project is the centre of the solid), the
axes the category's canonical axes (the fitted category frame; principal axes for deformables),
and per-axis normalised coordinates n = (p - com) / extents (NUNOCS, Wang et al. 2019: each axis
scaled on its own, so a longer board stretches the path along its length only). A tool pose
relative to the demonstration's object is mapped to the test object by keeping its NUNOCS
position and its orientation relative to the object's axes.

`carry` is that map for points around the object: inside the object's box (|n| <= 1/2 on an axis)
the coordinate keeps its NUNOCS value; beyond a face it keeps its metric distance from that face.
A flat receptacle's thickness is what its perception knows least (a board seen from above: its
top and the clearance cut above the table), and a path 5 cm above a board 4 cm thick in the video
must stay 5 cm above a board 2 cm thick, not come down to 2.5 cm: normalising a height beyond the
box by the box's thickness would scale every approach, depth and lift by the two thickness
estimates' ratio. Inside the box, and on axes where the point lies within the box, it is NUNOCS.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CanonicalFrame:
    world_from_object: np.ndarray     # (4,4) the object's frame (category frame or principal axes)
    com: np.ndarray                   # (3,) centre of mass in the object's frame
    extents: np.ndarray               # (3,) box extents along the object's axes (m)

    def __post_init__(self):
        e = np.asarray(self.extents, float)
        if e.shape != (3,) or not np.all(e > 0) or not np.all(np.isfinite(e)):
            raise ValueError(f"NUNOCS frame: extents must be 3 positive numbers, got {self.extents!r}")
        R = np.asarray(self.world_from_object, float)[:3, :3]
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise ValueError("NUNOCS frame: world_from_object must be a rigid transform (right-handed rotation)")

    @staticmethod
    def of_box(world_from_object: np.ndarray, lo, hi) -> "CanonicalFrame":
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        return CanonicalFrame(np.asarray(world_from_object, float), (lo + hi) / 2, hi - lo)

    def level(self) -> "CanonicalFrame":
        """The frame stood upright on the table: every category's canonical frame is z-up as the object
        rests (psag.graph.fit.CATEGORY_UP) and both worlds are z-up, so of the 24 right-angle turns of
        the axes the one bringing an axis nearest world up onto z (the nearest the fitted frame among
        those), then the smallest tilt bringing that axis onto world up; extents go with their axes and
        the CoM stays where it is. A fit that lies an upright cup on its side, or tilts a board by a
        few degrees, then carries heights as heights; a frame already z-up is only untilted."""
        T = np.asarray(self.world_from_object, float)
        R0 = T[:3, :3]
        P = max(_TURNS, key=lambda P: (round(float((R0 @ P)[2, 2]), 9), float(np.trace(P))))
        R = R0 @ P
        R = _swing(R[:, 2], np.array([0.0, 0.0, 1.0])) @ R
        com_w = R0 @ np.asarray(self.com, float)
        out = np.eye(4)
        out[:3, :3], out[:3, 3] = R, T[:3, 3]
        return CanonicalFrame(out, R.T @ com_w, np.abs(P.T) @ np.asarray(self.extents, float))

    def to_nunocs(self, points_world: np.ndarray) -> np.ndarray:
        T = np.asarray(self.world_from_object, float)
        local = (np.atleast_2d(points_world) - T[:3, 3]) @ T[:3, :3]
        return (local - self.com) / self.extents

    def from_nunocs(self, n: np.ndarray) -> np.ndarray:
        T = np.asarray(self.world_from_object, float)
        local = self.com + np.atleast_2d(n) * self.extents
        return local @ T[:3, :3].T + T[:3, 3]


def _rotations_of_the_cube() -> list[np.ndarray]:
    import itertools
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            P = np.zeros((3, 3))
            P[list(perm), range(3)] = signs
            if np.linalg.det(P) > 0:
                out.append(P)
    return out


_TURNS = _rotations_of_the_cube()


def _swing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector a onto unit vector b (a not opposite b)."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    v, c = np.cross(a, b), float(np.clip(a @ b, -1.0, 1.0))
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3)
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1.0 + c)


def carry(demo: CanonicalFrame, test: CanonicalFrame, points_world: np.ndarray) -> np.ndarray:
    """(N,3) world points around the demonstration's object carried to the test object: per axis of
    the canonical frames, NUNOCS inside the box (the same fraction of the extent from the CoM) and
    the same metric distance from the box's face beyond it (continuous at the face)."""
    P = np.atleast_2d(np.asarray(points_world, float))
    Td, Tt = np.asarray(demo.world_from_object, float), np.asarray(test.world_from_object, float)
    u = (P - Td[:3, 3]) @ Td[:3, :3] - np.asarray(demo.com, float)
    hd, ht = np.asarray(demo.extents, float) / 2, np.asarray(test.extents, float) / 2
    inside = np.abs(u) <= hd
    v = np.where(inside, u * ht / hd, np.sign(u) * (ht + np.abs(u) - hd))
    return (np.asarray(test.com, float) + v) @ Tt[:3, :3].T + Tt[:3, 3]


def retarget_poses(tool_world: np.ndarray, demo_frames: list[CanonicalFrame], test: CanonicalFrame) -> np.ndarray:
    """(T,4,4) world poses of a tool: tool_world[t] relative to demo_frames[t] (the demonstration's
    object at that time), carried onto the test object: its position by `carry` (NUNOCS inside the
    object's box, metric beyond its faces), the same orientation relative to the object's axes."""
    tool_world = np.asarray(tool_world, float)
    if len(tool_world) != len(demo_frames):
        raise ValueError(f"retarget: {len(tool_world)} tool poses but {len(demo_frames)} object frames")
    R_test = np.asarray(test.world_from_object, float)[:3, :3]
    out = np.tile(np.eye(4), (len(tool_world), 1, 1))
    for t, (X, f) in enumerate(zip(tool_world, demo_frames)):
        out[t, :3, 3] = carry(f, test, X[:3, 3][None])[0]
        R_demo = np.asarray(f.world_from_object, float)[:3, :3]
        out[t, :3, :3] = R_test @ R_demo.T @ X[:3, :3]
    return out


def carried_axes_frame(demo_object: CanonicalFrame, demo_anchor: CanonicalFrame, test_anchor: CanonicalFrame,
                       centre: np.ndarray, points_world: np.ndarray) -> CanonicalFrame:
    """A test object's canonical frame with the heading the anchor's map gives it: the demonstration object's
    axes turned by the anchor's map (both level, so a turn about the vertical), its origin at the test object's
    centre (`centre`, cell), its extents those of its points (`points_world`, its fitted shape in the cell)
    along those axes. The object's position and size on its receptacle are the test object's; its heading
    relative to the receptacle the demonstration's (a round or soft body's own axes are noise)."""
    R = (np.asarray(test_anchor.world_from_object, float)[:3, :3]
         @ np.asarray(demo_anchor.world_from_object, float)[:3, :3].T
         @ np.asarray(demo_object.world_from_object, float)[:3, :3])
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, np.asarray(centre, float)
    local = (np.atleast_2d(np.asarray(points_world, float)) - T[:3, 3]) @ R
    lo, hi = local.min(0), local.max(0)
    ext = np.maximum(hi - lo, 1e-4)
    return CanonicalFrame(T, np.zeros(3), ext)


def contact_weight(times: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """(T,) in [0, 1]: 1 from the first to the last frame in contact, easing (smoothstep) from 0 at the first
    frame up to the first contact and from the last contact down to 0 at the last frame (no time constant:
    the whole approach and the whole retreat); zeros where there is no contact."""
    t, c = np.asarray(times, float), np.asarray(contact, bool)
    w = np.zeros(len(t))
    if not c.any():
        return w
    k0, k1 = int(np.flatnonzero(c)[0]), int(np.flatnonzero(c)[-1])
    w[k0:k1 + 1] = 1.0
    ease = lambda s: 3 * s ** 2 - 2 * s ** 3
    if k0 > 0:
        s = np.clip((t[:k0] - t[0]) / max(t[k0] - t[0], 1e-12), 0.0, 1.0)
        w[:k0] = ease(s)
    if k1 < len(t) - 1:
        s = np.clip((t[-1] - t[k1 + 1:]) / max(t[-1] - t[k1], 1e-12), 0.0, 1.0)
        w[k1 + 1:] = ease(s)
    return w


@dataclass(frozen=True)
class ObjectShift:
    """The horizontal correction that carries the demonstrated contact region onto the test object: the
    anchor's map (`carry` through the receptacle) puts a point where the demonstration's object lay on its
    receptacle; this one moves it (horizontally: heights stay the receptacle's, a cut still goes down to the
    board) to where `carry` through the object's own frames puts it, the same NUNOCS point of the test object."""
    demo_anchor: CanonicalFrame
    test_anchor: CanonicalFrame
    demo_object: CanonicalFrame
    test_object: CanonicalFrame

    def __call__(self, points_world: np.ndarray) -> np.ndarray:
        P = np.atleast_2d(np.asarray(points_world, float))
        d = carry(self.demo_object, self.test_object, P) - carry(self.demo_anchor, self.test_anchor, P)
        d[:, 2] = 0.0
        return d
