"""A pour aims at the receptacle: where the PSAG has the tool deliver a flowing material into its receptacle
(the liquid touching the carton, then the cup), the robot's pouring tool leans toward the receptacle's axis.

A pour's stream leaves the lip in the vertical plane the tool leans in (the carton's axis tips toward its
lip), so it lands in the cup only where that plane passes through the cup's axis. The video's tool pose
carries that heading with its fit's error: the demonstration's carton leaned across the line to its cup by
70-90 deg in the default PSAGs of the ground-truth and the perceived video alike (its position there is 3-4
cm off), and a heading off by that much pours beside a 4 cm cup whatever the lip's distance. The tool's
poses are therefore turned about the vertical through the lip (the category frame's origin, so the lip's
path stays as the map puts it) by one angle: the one that brings the lean of its most-tilted poses (those
within POUR_TILT_SHARE of the greatest tilt, where it pours) onto the direction from the lip to the
receptacle's axis, their circular mean.
"""
from __future__ import annotations

import numpy as np

POUR_TILT_SHARE = 0.75        # poses tilted at least this share of the greatest tilt are the pour's
MIN_POUR_TILT_DEG = 30.0      # a path never tilted this far from upright pours nothing: left as it is


def pour_target(rt) -> np.ndarray | None:
    """The test receptacle's axis (its canonical frame's origin, cell) of a retargeted demonstration
    (psag.transfer.run.Retargeted) whose PSAG delivers a flowing material into its receptacle; None
    otherwise."""
    demo = rt.demo
    if not getattr(demo, "delivers", False) or demo.anchor_role != "receptacle":
        return None
    return np.asarray(rt.frame.world_from_object, float)[:3, 3].copy()


def toward(X: np.ndarray, axis_point: np.ndarray) -> tuple[np.ndarray, float]:
    """(poses, turn [deg]) of a pouring tool's category-frame poses X (origin at the lip, z up its axis)
    turned about the vertical through each pose's origin by the one angle that makes its pour lean toward
    `axis_point` (module docstring); a path that never tilts MIN_POUR_TILT_DEG is returned as it is."""
    X = np.asarray(X, float)
    z = X[:, :3, 2]
    tilt = np.degrees(np.arccos(np.clip(z[:, 2], -1.0, 1.0)))
    if tilt.max() < MIN_POUR_TILT_DEG:
        return X.copy(), 0.0
    pours = np.flatnonzero(tilt >= POUR_TILT_SHARE * tilt.max())
    turns = []
    for k in pours:
        lean, to = z[k, :2], np.asarray(axis_point, float)[:2] - X[k, :2, 3]
        if np.linalg.norm(lean) < 1e-9 or np.linalg.norm(to) < 1e-9:
            continue
        turns.append(np.arctan2(lean[0] * to[1] - lean[1] * to[0], lean @ to))
    if not turns:
        return X.copy(), 0.0
    a = float(np.arctan2(np.mean(np.sin(turns)), np.mean(np.cos(turns))))
    c, s = np.cos(a), np.sin(a)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out = X.copy()
    out[:, :3, :3] = Rz @ X[:, :3, :3]
    return out, float(np.degrees(a))
