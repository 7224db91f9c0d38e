"""Small analytic cases for the grounding optimizer: an elastic block on the floor and a box pusher."""
from __future__ import annotations

import dataclasses

import numpy as np

import psag.sim as sim
from psag.ground.config import GroundConfig
from psag.ground.optimize import Goal, Problem
from psag.ground.reference import pose_matrix
from psag.ground.twin import Twin, TwinCollider

STEPS, SUBSTEPS = 3, 30
BLOCK_C = np.array([0.09, 0.1, 0.045])        # block centre, half extents 0.02, 0.02, 0.015 (floor at 0.03)
PUSHER_X = 0.06                               # pusher centre, half extents 0.008, 0.03, 0.02: touching the block


def scene(pusher_z: float = 0.05) -> sim.Scene:
    cfg = sim.SimConfig(box_lo=(0, 0, 0), box_hi=(0.2, 0.2, 0.2), res=20, dt=4e-4, substeps=SUBSTEPS)
    block = sim.ParticleBody.fill("block", sim.material("jelly"), [sim.Shape.box((0.02, 0.02, 0.015))],
                                  pos=tuple(BLOCK_C), spacing=cfg.dx / 2, seed=0)
    pusher = sim.Collider("pusher", [sim.Shape.box((0.008, 0.03, 0.02))], pos=(PUSHER_X, 0.1, pusher_z),
                          friction=0.5, push_out=False)
    return sim.Scene(cfg, [block], [pusher])


def twin(sc: sim.Scene) -> Twin:
    col = sc.colliders[0]
    return Twin("block_push", sc, 0.0, {"block": "jelly"}, {"pusher": TwinCollider("pusher", True, col)},
                ["pusher"], 1.0)


def reference_twists(vx: float = 0.1) -> np.ndarray:
    tw = np.zeros((STEPS, 1, 6))
    tw[:, 0, 0] = vx
    return tw


def tool_refs(sc: sim.Scene, tw: np.ndarray) -> np.ndarray:
    """The pusher's poses ending each step under tw (its position integrates v exactly)."""
    c = sc.colliders[0]
    T = sc.config.step_duration
    return np.stack([pose_matrix(np.asarray(c.pos) + T * tw[: k + 1, 0, :3].sum(0), c.quat) for k in range(STEPS)])[None]


def problem(sc: sim.Scene, s: sim.Simulator, lambdas=(1.0, 1.0, 0.0), target_shift=(0.02, 0, 0), contact_points=None,
            tool_tw=None, **cfg_kw) -> Problem:
    cfg = dataclasses.replace(GroundConfig(), lambda1=lambdas[0], lambda2=lambdas[1], lambda3=lambdas[2],
                              lr=0.05, **cfg_kw)
    pairs = [] if contact_points is None else [("pusher", "block", np.asarray(contact_points, float))]
    goal = Goal(0, np.arange(STEPS), pairs, None, True)
    body = np.tile(BLOCK_C + np.asarray(target_shift), (STEPS, 1))
    refs = tool_refs(sc, reference_twists() if tool_tw is None else tool_tw)
    return Problem(twin(sc), s, cfg, goal, refs, {"block": body}, {})
