"""The augmented PSAG: the grounded trajectory on the nodes, the twin's forces on the edges.

Nodes: an actuated node's pose in every frame becomes the twin's (interpolated between action-step
boundaries), and the receptacle-frame poses are recomputed from the updated world poses. Edges:
each contact edge between a twin collider and a material node gets the twin's wrench of the action
step holding its frame: force by src on dst (world), torque about dst's origin; a collider touching
several material nodes in a frame shares its wrench by their counts of contact points (as the
corpus records its ground truth). Other edges keep null force and torque.
"""
from __future__ import annotations

import numpy as np
from psag.ground.actions import material_nodes
from psag.ground.optimize import Grounding, root_of
from psag.ground.reference import Psag, interp_pose, pose_matrix, quat_wxyz


def pose_at_time(g: Grounding, col: int, t: float) -> np.ndarray:
    """The twin's pose of collider `col` at time t, between its action-step boundary poses."""
    P = np.stack([pose_matrix(r[:3], r[3:]) for r in g.poses[:, col]])
    return interp_pose(g.schedule.times(), P, t)


def step_of(g: Grounding, t: float) -> int:
    return int(np.clip(np.floor((t - g.schedule.t0) / g.schedule.dt + 1e-9), 0, g.schedule.n_steps - 1))


def node_rows(psag: Psag, g: Grounding, collider_names: list[str]) -> list[dict]:
    rows = [dict(r) for r in psag.tables["nodes"].to_pylist()]
    for r in rows:
        if r["node"] in g.twin.actuated:
            T = pose_at_time(g, collider_names.index(r["node"]), r["time"])
            r["pos_world"], r["quat_world"] = T[:3, 3].tolist(), quat_wxyz(T[:3, :3]).tolist()
    world = {(r["frame"], r["node"]): pose_matrix(r["pos_world"], r["quat_world"]) for r in rows}
    for r in rows:
        rec = world.get((r["frame"], r["receptacle"])) if r["receptacle"] else None
        if rec is not None:
            T = np.linalg.inv(rec) @ world[(r["frame"], r["node"])]
            r["pos_receptacle"], r["quat_receptacle"] = T[:3, 3].tolist(), quat_wxyz(T[:3, :3]).tolist()
    return rows


def edge_rows(psag: Psag, g: Grounding, collider_names: list[str]) -> list[dict]:
    rows = [dict(r) for r in psag.tables["edges"].to_pylist()]
    mat = {n for n in material_nodes(psag) if root_of(psag, n) in g.twin.bodies}
    cols = set(g.twin.colliders)
    centre = {(r["frame"], r["node"]): np.asarray(r["pos_world"]) for r in psag.tables["nodes"].to_pylist()}

    def pair(r):
        if r["relation"] != "contact" or not r["contact"]:
            return None
        if r["src"] in cols and r["dst"] in mat:
            return r["src"], r["dst"]
        if r["dst"] in cols and r["src"] in mat:
            return r["dst"], r["src"]
        return None

    share: dict[tuple[int, str], int] = {}
    for r in rows:
        p = pair(r)
        if p:
            share[(r["frame"], p[0])] = share.get((r["frame"], p[0]), 0) + max(1, len(r["contact_points"] or []))
    for r in rows:
        p = pair(r)
        if p is None:
            continue
        col, m = p
        ci = collider_names.index(col)
        k = step_of(g, r["time"])
        frac = max(1, len(r["contact_points"] or [])) / share[(r["frame"], col)]
        f_on_col, tau_o = g.wrench[k, ci, :3] * frac, g.wrench[k, ci, 3:] * frac
        if r["src"] == col:                          # the collider on the material: torque about the material node
            o = pose_at_time(g, ci, r["time"])[:3, 3]
            c = centre.get((r["frame"], m), o)
            r["force"] = (-f_on_col).tolist()
            r["torque"] = (-(tau_o + np.cross(o - c, f_on_col))).tolist()
        else:                                        # the material on the collider: torque about its origin
            r["force"], r["torque"] = f_on_col.tolist(), tau_o.tolist()
    return rows
