"""A small hand-built vegetable cut for the methods: a demonstration PSAG (board, cucumber, knife in the
demo's table frame), a three-shape library, and fitted test scenes (the board and cucumber placed in
the cell, moved or scaled on demand)."""
from __future__ import annotations

import dataclasses
import pathlib
from types import SimpleNamespace

import numpy as np
from scipy.spatial.transform import Rotation

from psag.contracts import EDGES, NODES, SUBTASKS
from psag.geometry import quat
from psag.transfer.config import TransferConfig
from psag.transfer.scene_model import FittedObject, SceneModel

FRAMES = 6
DT = 0.4                                       # s between frames
BOARD = np.array([0.30, 0.20, 0.02])           # extents, m
CUCUMBER = np.array([0.14, 0.04, 0.04])
BOARD_POS = np.array([0.0, 0.0, 0.01])         # demo table frame (its centre)
CUCUMBER_POS = np.array([0.02, 0.01, 0.04])
CONTACT = (2, 3, 4, 5)                         # frames with the knife in the cucumber
CATEGORIES = ("board", "cucumber", "knife")


def library(folder: pathlib.Path) -> np.ndarray:
    """A shape library of one board, one cucumber, one knife (psag.shapes' procedural shapes)."""
    import json

    from psag.shapes.library import make_shape
    shapes = [make_shape(c, 0, 384) for c in CATEGORIES]
    folder.mkdir(parents=True, exist_ok=True)
    pts = np.stack([s.points for s in shapes]).astype(np.float32)
    np.savez_compressed(folder / "library.npz", points=pts, categories=np.array(CATEGORIES),
                        seeds=np.array([s.seed for s in shapes]), sizes=np.array([json.dumps(s.size) for s in shapes]))
    return pts.astype(float)


def knife_path(R: np.ndarray, offset=(0.0, 0.0, 0.0), drop: float = 0.10) -> np.ndarray:
    """(FRAMES,4,4) the knife above the cucumber, then down through it (demo table frame)."""
    X = np.tile(np.eye(4), (FRAMES, 1, 1))
    X[:, :3, :3] = R
    z = np.interp(np.arange(FRAMES), [0, 1, 5], [0.06 + drop, 0.07, 0.02])
    X[:, :3, 3] = np.c_[np.linspace(0.0, 0.03, FRAMES) + CUCUMBER_POS[0], np.full(FRAMES, CUCUMBER_POS[1]), z]
    X[:, :3, 3] += offset
    return X


def _node(frame, node, label, role, pos, R, scale, shape_index, receptacle=None):
    return {"frame": frame, "time": frame * DT, "node": node, "label": label, "role": role, "level": 1, "parent": None,
            "pos_world": list(map(float, pos)), "quat_world": quat(R).tolist(), "receptacle": receptacle,
            "pos_receptacle": None, "quat_receptacle": None, "scale": list(map(float, scale)),
            "size_nunocs": list(map(float, np.asarray(scale) / max(scale))), "n_points": 100,
            "shape_category": label, "shape_index": shape_index, "shape_similarity": 0.9}


def _edge(frame, src, dst, points, normal, force=None):
    p = np.asarray(points, float)
    return {"frame": frame, "time": frame * DT, "src": src, "dst": dst, "relation": "contact", "contact": True,
            "min_distance": -0.001, "closest_src": p.mean(0).tolist(), "closest_dst": p.mean(0).tolist(),
            "closest_src_nunocs": None, "closest_dst_nunocs": None, "contact_points": p.astype(np.float32).tolist(),
            "contact_normal": list(map(float, normal)), "contact_area": 1e-4,
            "force": None if force is None else list(map(float, force)), "torque": None if force is None else [0.0] * 3}


def write_psag(folder: pathlib.Path, X_knife: np.ndarray, force: bool = False,
               X_contact: np.ndarray | None = None, offset=(0.0, 0.0, 0.0)) -> pathlib.Path:
    """The demonstration PSAG: the board (receptacle), the cucumber on it (object), the knife (tool) along
    X_knife; the contact regions on the cucumber under X_contact (default: the knife's own path).
    `offset`: the whole scene shifted in the PSAG's table frame (its origin elsewhere than under the board)."""
    X_contact = X_knife if X_contact is None else X_contact
    o = np.asarray(offset, float)
    board, cucumber = BOARD_POS + o, CUCUMBER_POS + o
    nodes, edges = [], []
    I = np.eye(3)
    for f in range(FRAMES):
        nodes.append(_node(f, "board", "board", "receptacle", board, I, BOARD, 0))
        nodes.append(_node(f, "cucumber", "cucumber", "object", cucumber, I, CUCUMBER, 1, "board"))
        nodes.append(_node(f, "knife", "knife", "tool", X_knife[f, :3, 3] + o, X_knife[f, :3, :3], [0.2, 0.03, 0.002],
                           2, "board"))
        edges.append(_edge(f, "board", "cucumber", [cucumber - [0, 0, 0.02], cucumber - [0.05, 0, 0.02],
                                                    cucumber + [0.05, 0, -0.02]], [0, 0, -1]))
    for f in CONTACT:        # the contact region on the cucumber: a short line under the knife's origin, across it
        p = X_contact[f, :3, 3] + o
        region = [p + [dx, dy, 0.0] for dx in (-0.01, 0.0, 0.01) for dy in (-0.01, 0.01)]
        edges.append(_edge(f, "knife", "cucumber", region, [0, 0, 1], [1.0, 0.0, -4.0] if force else None))
    subtasks = [{"subtask": 0, "start_frame": 0, "end_frame": CONTACT[0], "t_start": 0.0, "t_end": CONTACT[0] * DT,
                 "label": "initial", "trigger": "start", "src": None, "dst": None, "goal_frame": CONTACT[0],
                 "goal_contacts": [["board", "cucumber"], ["cucumber", "knife"]]},
                {"subtask": 1, "start_frame": CONTACT[0], "end_frame": FRAMES, "t_start": CONTACT[0] * DT,
                 "t_end": FRAMES * DT, "label": "knife touches cucumber", "trigger": "contact_made", "src": "cucumber",
                 "dst": "knife", "goal_frame": FRAMES - 1,
                 "goal_contacts": [["board", "cucumber"], ["cucumber", "knife"]]}]
    folder.mkdir(parents=True, exist_ok=True)
    NODES.write(nodes, folder / "nodes.parquet")
    EDGES.write(edges, folder / "edges.parquet")
    SUBTASKS.write(subtasks, folder / "subtasks.parquet")
    return folder


def pose(pos, yaw_deg: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", yaw_deg, degrees=True).as_matrix()
    T[:3, 3] = pos
    return T


def box_surface(extents, n: int = 1500, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    h = np.asarray(extents, float) / 2
    p = rng.uniform(-h, h, (n, 3))
    k = rng.integers(0, 3, n)
    p[np.arange(n), k] = np.where(rng.integers(0, 2, n) == 1, h[k], -h[k])
    return p


def board_object(lib_points: np.ndarray, M: np.ndarray, scale=(1.0, 1.0, 1.0), extents=BOARD) -> FittedObject:
    """The fitted test board: the library board at `extents` x `scale` (per axis), its centre at M (cell)."""
    pts = lib_points[0]
    lo, hi = pts.min(0), pts.max(0)
    local = (pts - (lo + hi) / 2) * np.asarray(extents) * np.asarray(scale) / (hi - lo)
    world = local @ M[:3, :3].T + M[:3, 3]
    return FittedObject("board_1", "board", False, 0.9, world, M.copy(), local, 0.001)


def cucumber_object(M: np.ndarray) -> FittedObject:
    local = box_surface(CUCUMBER, 800, 1)
    return FittedObject("cucumber_1", "cucumber", True, 0.9, local @ M[:3, :3].T + M[:3, 3], M.copy(), local)


def scene_model(lib_points, M_board: np.ndarray, scale=(1.0, 1.0, 1.0), board: bool = True) -> SceneModel:
    """The test scene: the board centred at M_board (cell), the cucumber on it where the demo's lay on its board."""
    M_cuc = M_board @ pose(np.asarray(scale) * (CUCUMBER_POS - BOARD_POS))
    objs = ([board_object(lib_points, M_board, scale)] if board else []) + [cucumber_object(M_cuc)]
    return SceneModel(np.zeros((0, 3)), np.zeros((0, 3)), np.array([0.0, 0.0, 1.0, 0.0]), objs)


def transfer_config() -> TransferConfig:
    """The default transfer settings, small: few IK restarts, a tiny twin for Eq. 1 (its references
    unsmoothed, so a path's first pose is the twin's start)."""
    from psag.ground.config import GroundConfig
    from psag.robot.config import RobotConfig
    cfg = TransferConfig()
    return dataclasses.replace(cfg, robot=dataclasses.replace(RobotConfig(), ik_restarts=3),
                               ground=GroundConfig(res=12, particles=150, iterations=1, action_dt=0.4, segment=16,
                                                  smooth_frames=0.0))


def context(tmp: pathlib.Path, name: str, model: SceneModel, demo: pathlib.Path, lib_points, shapes: pathlib.Path,
            cfg: TransferConfig, params=None):
    from psag.execute.methods import MethodContext
    work = tmp / name
    work.mkdir(parents=True, exist_ok=True)
    return MethodContext("cutting_vegetable", "cutting_vegetable_tomato", "cutting_vegetable_tomato-s0", None, {},
                         model, SimpleNamespace(points=lib_points), demo, demo, shapes, cfg, params or {}, work)


def tool_arm(mp):
    return next(ap for ap in mp.program.arms.values() if ap.tool == "knife")
