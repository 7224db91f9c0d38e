"""Hand-built outcome folders of the execute contract (written by psag/execute/runner.py), written from numpy:
status.json, observables.parquet, final_state.npz, world.json."""
from __future__ import annotations

import json
import pathlib

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

H = 0.005   # particle lattice spacing (m)


def lattice(nx: int, ny: int, nz: int, lo=(0.0, 0.0, 0.0), h: float = H) -> np.ndarray:
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), -1).reshape(-1, 3)
    return (np.asarray(lo) + h * (g + 0.5)).astype(np.float32)


def observables(steps: int = 40, tool_force=1.0, support_force=1.0, contact=None, expected=None,
                obstacle_min=np.nan) -> dict:
    t = np.arange(steps) * 0.002
    full = lambda v, dt=float: np.broadcast_to(np.asarray(v, dt), (steps,)).copy()
    return {"time": t, "tool_force_N": full(tool_force), "support_force_N": full(support_force),
            "tool_contact": full(True if contact is None else contact, bool),
            "contact_expected": full(True if expected is None else expected, bool),
            "obstacle_min_m": full(obstacle_min)}


def shape(kind: str, params, pos=(0, 0, 0), quat=(1, 0, 0, 0)) -> dict:
    return {"type": kind, "params": list(map(float, params)), "pos": list(map(float, pos)),
            "quat": list(map(float, quat))}


def collider(name: str, role: str, shapes: list[dict], cavity: dict | None = None, pos=(0, 0, 0),
             quat=(1, 0, 0, 0)) -> dict:
    return {"name": name, "role": role, "shapes": shapes, "cavity": cavity, "pos": list(map(float, pos)),
            "quat": list(map(float, quat))}


def write(folder: pathlib.Path, task: str, x0: np.ndarray, x: np.ndarray, obs: dict | None = None,
          colliders=(), obstacle: str | None = None, body: str = "food", status: str = "completed",
          method: str = "psag") -> pathlib.Path:
    """One method's outcome folder: a single material body `body` moved from x0 to x."""
    folder = pathlib.Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "status.json").write_text(json.dumps(
        {"method": method, "trial": folder.parent.name, "status": status,
         "cause": "" if status == "completed" else f"{status} at step 7", "seconds": 1.0,
         "control": "hybrid", "k2": 0.003, "duration_s": 0.08}))
    if status != "completed":
        return folder
    pq.write_table(pa.table(obs or observables()), folder / "observables.parquet")
    n = len(x0)
    np.savez(folder / "final_state.npz", x0=np.asarray(x0, np.float32), x=np.asarray(x, np.float32),
             body=np.zeros(n, np.int16), body_names=np.array([body]), mass=np.full(n, 1e-4, np.float32),
             spacing=np.float64(H))
    (folder / "world.json").write_text(json.dumps(
        {"task": task, "bodies": [{"name": body, "category": "x", "preset": "x", "E": 1e5, "yield_stress": 1e4}],
         "colliders": list(colliders), "obstacle": obstacle, "supports": {"board": 0.0},
         "cell_from_table": np.eye(4).tolist()}))
    return folder


def split(x0: np.ndarray, left: np.ndarray, gap: float = 4 * H) -> np.ndarray:
    """x0 with the `left` particles moved -gap/2 along x and the others +gap/2: two pieces."""
    x = x0.copy()
    x[left, 0] -= gap / 2
    x[~left, 0] += gap / 2
    return x
