"""An articulated hand proxy: a palm box and capsule fingers whose three joints curl about one axis.

Hand frame: x runs along the grasped handle's axis, the palm lies below the axis (-z) with its
distal edge under it, and fingers leave that edge towards +y and curl about the axis (closure 1 wraps
them around a cylinder of radius `grasp_radius`). The thumb leaves the palm's side and curls the
other way. `hand_parts` gives the capsules and box in the hand frame: for rendering, for distance
queries and, for a hand that holds an object still, as static collider shapes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PALM_HALF = (0.042, 0.045, 0.011)      # half width (x), half length (y), half thickness (z)
FINGER_RADIUS = 0.0085
FINGER_X = (-0.029, -0.0095, 0.0095, 0.029)
FINGER_SEGMENTS = ((0.042, 0.026, 0.02), (0.046, 0.029, 0.021), (0.044, 0.027, 0.02), (0.035, 0.021, 0.018))
THUMB_SEGMENTS = (0.038, 0.03)


@dataclass(frozen=True)
class HandParts:
    palm_center: np.ndarray                         # (3,)
    palm_half: tuple[float, float, float]
    capsules: list[tuple[np.ndarray, np.ndarray]]   # (p0, p1) segment ends, radius FINGER_RADIUS


def _chain(base: np.ndarray, direction: np.ndarray, lengths, angles, axis: np.ndarray):
    """Segment ends of a planar finger chain turning by angles[k] about `axis` at each joint."""
    from scipy.spatial.transform import Rotation

    pts, d, p = [], direction / np.linalg.norm(direction), base.copy()
    for length, ang in zip(lengths, angles):
        d = Rotation.from_rotvec(axis * ang).apply(d)
        q = p + d * length
        pts.append((p.copy(), q))
        p = q
    return pts


def _wrap_turns(base_yz, dir_yz, lengths, r: float, sense: float) -> list[float]:
    """Joint turns of a chain wrapped round a circle of radius r: each segment runs along the
    forward tangent line from its start point, so no segment enters the circle."""
    turns, p, d = [], np.asarray(base_yz, float), np.asarray(dir_yz, float)
    for L in lengths:
        rho = max(float(np.linalg.norm(p)), r)
        u = -p / np.linalg.norm(p)
        # tangent direction: the to-centre direction turned away from the centre by asin(r / rho)
        b = sense * np.arcsin(min(1.0, r / rho))
        new = np.array([np.cos(-b) * u[0] - np.sin(-b) * u[1], np.sin(-b) * u[0] + np.cos(-b) * u[1]])
        turn = sense * np.arctan2(d[0] * new[1] - d[1] * new[0], d @ new)
        turn = float(np.clip(turn, 0.0, np.radians(150.0)))
        c, s = np.cos(sense * turn), np.sin(sense * turn)
        d = np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])
        turns.append(turn)
        p = p + L * d
    return turns


def hand_parts(closure: float, grasp_radius: float) -> HandParts:
    """The hand's shapes at `closure` in [0, 1] (0 flat, 1 wrapped around a cylinder of grasp_radius)."""
    c = float(np.clip(closure, 0.0, 1.0))
    r = grasp_radius + FINGER_RADIUS + 0.0005      # finger axis circle around the handle axis
    palm_top = -(grasp_radius + 0.0005)
    palm_center = np.array([0.0, -PALM_HALF[1] + FINGER_RADIUS, palm_top - PALM_HALF[2]])
    capsules = []
    for x, lengths in zip(FINGER_X, FINGER_SEGMENTS):
        # rotating +y towards +z about +x curls the fingers up around the handle
        turns = _wrap_turns((0.0, -r), (1.0, 0.0), lengths, r, +1.0)
        capsules += _chain(np.array([x, 0.0, -r]), np.array([0, 1.0, 0]), lengths,
                           [c * a for a in turns], np.array([1.0, 0, 0]))
    # thumb: leaves the palm's -y side and curls the other way round the handle
    phi0 = np.radians(-70.0)
    tbase = np.array([-0.047, r * np.sin(phi0), -r * np.cos(phi0)])
    tdir = np.array([0.0, -np.cos(phi0), -np.sin(phi0)])
    turns = _wrap_turns(tbase[1:], tdir[1:], THUMB_SEGMENTS, r, -1.0)
    capsules += _chain(tbase, tdir, THUMB_SEGMENTS, [c * a for a in turns], np.array([-1.0, 0, 0]))
    return HandParts(palm_center, PALM_HALF, capsules)
