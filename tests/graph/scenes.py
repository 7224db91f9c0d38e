"""Hand-built point-cloud scenes with known answers, shared by the graph tests."""
from __future__ import annotations

import numpy as np

from psag.graph.points import Observation


def box_points(lo, hi, spacing: float = 0.004) -> np.ndarray:
    """Points on the surface of an axis-aligned box, about `spacing` apart."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    axes = [np.arange(lo[k], hi[k] + 1e-9, spacing) for k in range(3)]
    pts = []
    for k in range(3):
        i, j = [a for a in range(3) if a != k]
        u, v = np.meshgrid(axes[i], axes[j], indexing="ij")
        for val in (lo[k], hi[k]):
            p = np.zeros((u.size, 3))
            p[:, i], p[:, j], p[:, k] = u.ravel(), v.ravel(), val
            pts.append(p)
    return np.unique(np.round(np.vstack(pts), 9), axis=0)


def observation(frames: list[dict[str, np.ndarray]], video: str = "handmade") -> Observation:
    n = len(frames)
    names = sorted({k for f in frames for k in f})
    return Observation(video, np.arange(n) * 0.1, {i + 1: k for i, k in enumerate(names)}, frames,
                       np.tile(np.eye(3), (n, 1, 1)), np.tile(np.eye(4), (n, 1, 1)), np.zeros((n, 4, 4), np.uint16))


def cutting_scene(n_frames: int = 8) -> list[dict[str, np.ndarray]]:
    """hand grips the knife from frame 2, the knife reaches the cucumber at frame 4 and stays; the cucumber
    rests on the board, the board on the table, a mug rests on the table far away; nothing but hand and
    knife moves (the knife and hand come down along z)."""
    table = box_points((-0.3, -0.3, -0.02), (0.3, 0.3, 0.0), 0.01)
    board = box_points((-0.1, -0.08, 0.0), (0.1, 0.08, 0.015))
    cucumber = box_points((-0.06, -0.02, 0.015), (0.06, 0.02, 0.055))
    mug = box_points((0.2, 0.2, 0.0), (0.26, 0.26, 0.09))
    frames = []
    for t in range(n_frames):
        knife_z = 0.055 + max(0.0, 0.02 * (4 - t))         # touches the cucumber's top from frame 4
        knife = box_points((-0.01, -0.002, knife_z), (0.01, 0.002, knife_z + 0.03), 0.002)
        hand_z = knife_z + 0.03 + (0.0 if t >= 2 else 0.03 * (2 - t))   # grips from frame 2
        hand = box_points((-0.03, -0.02, hand_z), (0.03, 0.02, hand_z + 0.02))
        frames.append({"table": table, "board": board, "cucumber": cucumber, "mug": mug, "knife": knife, "right_hand": hand})
    return frames
