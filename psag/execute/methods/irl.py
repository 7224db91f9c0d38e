"""IRL baseline: Eq. 1 with the geometric and contact terms only, never the demonstrated trajectory.

The paper's IRL row (Sec. IV, "IRL optimizes object relationships without using trajectories"):
what the video gives as relations (the PSAG's contacts, their contact regions on the object, the
cut's separation, the subtask goals), carried into the cell on the test anchor (NUNOCS, as the
transfer carries them), is the objective; the reference-trajectory term is off (lambda2 = 0) and
the optimisation does not start from the demonstration. It starts from a plain plunge: the tool
held in the robot's start orientation `clearance` above the top of the test object the tool
touches most in the PSAG (the nearest fitted object to that node's carried position), still until
the PSAG's contact phase begins, then straight down along the table normal through the object to
its lowest point by the end of the contact phase, and still after. psag.ground's pipeline (the twin
of the transferred PSAG at the test objects' size, Adam per subtask) optimises it on the test
scene; the program follows the optimised tool poses with position control and no force targets.
Only the frame times of the video (its clock, which the subtasks are counted in) are taken over.
"""
from __future__ import annotations

import pathlib

import numpy as np

from psag.execute.methods import MethodContext, MethodError, MethodProgram
from psag.execute.methods.common import (ContactPhase, as_method_error, contact_phase, ground_config, library_points,
                                         method_program, planned, retargeted, transferred_psag)

CLEARANCE_M = 0.05       # the plunge starts this far above the object's top


def start_orientation(ctx: MethodContext) -> np.ndarray:
    """The tool's category-frame orientation (cell) when the robot's tool is at its scenario start."""
    from psag.geometry import pose_matrix, quat_euler_deg
    from psag.robot.scenario import load_scenario
    from psag.transfer.config import SCENARIOS
    from psag.transfer.run import robot_tool

    scenario = load_scenario(SCENARIOS[ctx.task])
    arm, tool = robot_tool(scenario, ctx.transfer)
    start = scenario.arm(arm).start
    if start is None:
        return np.eye(3)
    m = ctx.transfer.tools[tool]
    return pose_matrix(start.pos, start.quat)[:3, :3] @ pose_matrix(m.pos, quat_euler_deg(m.rpy_deg))[:3, :3].T


def target_object(ctx: MethodContext, folder: pathlib.Path, phase: ContactPhase, anchor):
    """The fitted test object nearest the carried position of the node the tool touches most; the anchor
    where the tool touches nothing."""
    from psag.graph.reader import read_psag

    if phase.partner is None:
        return anchor
    rows = sorted((r for r in read_psag(folder)[0].to_pylist() if r["node"] == phase.partner), key=lambda r: r["frame"])
    if not rows or not ctx.model.objects:
        return anchor
    p = np.asarray(rows[0]["pos_world"], float)
    return min(ctx.model.objects, key=lambda o: float(np.linalg.norm(o.points.mean(0) - p)))


def plunge(ctx: MethodContext, obj, phase: ContactPhase, clearance: float = CLEARANCE_M) -> np.ndarray:
    """(T,4,4) tool poses: above `obj`'s top, then straight down through it during the contact phase."""
    pts = np.asarray(obj.points, float)
    lo, hi = pts.min(0), pts.max(0)
    xy = (lo[:2] + hi[:2]) / 2
    top, bottom = hi[2] + clearance, lo[2]
    n = len(phase.frames)
    on = np.flatnonzero(phase.expected)
    i0, i1 = (int(on[0]), int(on[-1])) if len(on) and on[-1] > on[0] else (0, n - 1)
    s = np.clip((np.arange(n) - i0) / max(i1 - i0, 1), 0.0, 1.0)
    X = np.tile(np.eye(4), (n, 1, 1))
    X[:, :3, :3] = start_orientation(ctx)
    X[:, 0, 3], X[:, 1, 3] = xy[0], xy[1]
    X[:, 2, 3] = top + s * (bottom - top)
    return X


def replace_track(folder: pathlib.Path, node: str, X: np.ndarray) -> None:
    """The node's poses in the PSAG of `folder` replaced by X (one per frame of its rows, in frame
    order); receptacle-frame poses recomputed."""
    from psag.contracts import NODES
    from psag.geometry import pose_matrix, quat
    from psag.graph.reader import read_psag

    rows = read_psag(folder)[0].to_pylist()
    mine = sorted((r for r in rows if r["node"] == node), key=lambda r: r["frame"])
    if len(mine) != len(X):
        raise MethodError(f"replace_track: {len(mine)} rows of {node!r}, {len(X)} poses")
    for r, T in zip(mine, X):
        r["pos_world"], r["quat_world"] = T[:3, 3].tolist(), quat(T[:3, :3]).tolist()
    world = {(r["frame"], r["node"]): pose_matrix(r["pos_world"], r["quat_world"]) for r in rows}
    for r in rows:
        rec = world.get((r["frame"], r["receptacle"])) if r["receptacle"] else None
        if rec is not None and node in (r["node"], r["receptacle"]):
            T = np.linalg.inv(rec) @ world[(r["frame"], r["node"])]
            r["pos_receptacle"], r["quat_receptacle"] = T[:3, 3].tolist(), quat(T[:3, :3]).tolist()
    NODES.write(rows, pathlib.Path(folder) / "nodes.parquet")


def optimised_from_plunge(ctx: MethodContext, rt, folder: pathlib.Path, method: str, **fixed):
    """Eq. 1 in the cell on the transferred PSAG of `folder`, its tool starting from the plunge
    (lambdas: the method's params, then `fixed`); (optimised reoptimise_in_cell result, its notes)."""
    from psag.transfer.run import reoptimise_in_cell

    phase = contact_phase(folder, rt.demo.tool, rt.X_tool)
    obj = target_object(ctx, folder, phase, rt.anchor)
    replace_track(folder, rt.demo.tool, plunge(ctx, obj, phase))
    r = reoptimise_in_cell(ground_config(ctx, **fixed), folder, ctx.shapes, ctx.scene,
                           pathlib.Path(ctx.work_dir) / "psag_grounded", library_points(ctx), rt.demo)
    if not r.ran:
        raise MethodError(f"{method}: Eq. 1 did not run on the test scene: {r.info['error']}")
    if r.X_tool is None:
        raise MethodError(f"{method}: Eq. 1 ran but gave no tool track of the PSAG's tool ({r.info['program_from']})")
    notes = {"initial_path": f"plunge through {obj.id} ({CLEARANCE_M} m above its top, down along the table normal "
                             f"to its lowest point over the contact phase)", "reoptimisation": r.info,
             "reoptimise_s": r.seconds}
    return r, notes


def program(ctx: MethodContext) -> MethodProgram:
    with as_method_error("irl"):
        rt = retargeted(ctx, ctx.demo_graph)
        folder = transferred_psag(ctx, rt, ctx.demo_graph)
        r, notes = optimised_from_plunge(ctx, rt, folder, "irl", lambda2=0.0)
        pp = planned(ctx, r.X_tool, rt.demo.times, None, rt.demo.tool_label, rt.frame.world_from_object[:3, 3], "irl")
        phase = contact_phase(folder, rt.demo.tool, r.X_tool)
    return method_program(pp, phase, "position", {"method": "irl", "psag": str(ctx.demo_graph), "anchor": rt.anchor.id,
                                                  "lambda2": 0.0, **notes})
