"""Actions: which nodes the twin drives, and their reference twists per action step.

A node is actuated when it is a hand or a rigid node of role `tool` (the role the PSAG infers for
what the hand wields), touches material in the PSAG (a contact edge with a deformable node or one
of its pieces), and moves over the video: its smoothed reference travels
more than `moving_m` or turns more than 10 degrees (the tool; the container in a pour; the holding
hand where it moves). A hand that wields a tool (in contact with a rigid tool node in more frames
than with material) acts through that tool: it is not actuated, and the twin leaves it out, as
the corpus's physics has no collider for a hand that grasps its tool (the slicer's hand grazes
the pizza in a few frames of its PSAG; a palm box driven through the pizza is no part of the cut).
Its reference pose at the action-step boundaries is its smoothed world pose, which is its pose in
its receptacle's frame (the PSAG's `receptacle`) as the twin places that receptacle
(reference_poses says why). A twist (v of the node origin, omega; world) per action step
carries one boundary pose onto the next.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from psag.ground.errors import GroundError
from psag.ground.reference import TABLE_CATEGORIES, Psag, Track
from psag.shapes.library import DEFORMABLE

TURN_RAD = np.radians(10.0)
MAX_CELLS_PER_SUBSTEP = 0.3     # psag.sim.diagnostics: faster tools destabilise the explicit step


@dataclass
class Schedule:
    """Action steps over the twin's window: step k spans [t0 + k dt, t0 + (k + 1) dt)."""
    t0: float
    dt: float
    n_steps: int
    subtask_of_step: np.ndarray          # (n_steps,) subtask index

    def times(self) -> np.ndarray:
        return self.t0 + self.dt * np.arange(self.n_steps + 1)

    def steps_of(self, subtask: int) -> np.ndarray:
        return np.where(self.subtask_of_step == subtask)[0]


def schedule(psag: Psag, action_dt: float) -> Schedule:
    t0, t1 = float(psag.times[0]), float(psag.times[-1])
    n = max(1, int(round((t1 - t0) / action_dt)))
    mids = t0 + action_dt * (np.arange(n) + 0.5)
    sub = np.zeros(n, int)
    for s in psag.subtasks:
        sub[mids >= s.t_start] = s.index
    return Schedule(t0, action_dt, n, sub)


def material_nodes(psag: Psag) -> set[str]:
    """Deformable nodes and their pieces."""
    out = set()
    for n, t in psag.tracks.items():
        root = t
        while root.parent and root.parent in psag.tracks:
            root = psag.tracks[root.parent]
        if root.deformable:
            out.add(n)
    return out


def _moves(t: Track, moving_m: float) -> bool:
    p = t.T[:, :3, 3]
    if np.max(np.linalg.norm(p - p[0], axis=1)) > moving_m:
        return True
    rel = np.einsum("ji,njk->nik", t.T[0, :3, :3], t.T[:, :3, :3])
    return bool(np.max(np.linalg.norm(Rotation.from_matrix(rel).as_rotvec(), axis=1)) > TURN_RAD)


def wielders(psag: Psag) -> set[str]:
    """Hands that wield a tool: in contact with a rigid node of role `tool` in more frames than with
    material (a hand holding the material it works on, the avocado's left hand, is not one)."""
    mat = material_nodes(psag)
    tools = {n for n, t in psag.tracks.items() if t.role == "tool" and not t.is_hand and n not in mat}
    out = set()
    for n, t in psag.tracks.items():
        if not t.is_hand:
            continue
        frames = {"tool": set(), "material": set()}
        for c in psag.contacts:
            if n in (c.src, c.dst):
                other = ({c.src, c.dst} - {n})
                if other & tools:
                    frames["tool"].add(c.frame)
                if other & mat:
                    frames["material"].add(c.frame)
        if len(frames["tool"]) > len(frames["material"]):
            out.add(n)
    return out


def actuated_nodes(psag: Psag, moving_m: float, sigma_frames: float) -> list[str]:
    mat = material_nodes(psag)
    if not mat:
        held = sorted(n for n, t in psag.tracks.items() if t.category in DEFORMABLE and t.role == "tool")
        why = (f"; {', '.join(held)} {'is' if len(held) == 1 else 'are'} of a deformable category but the PSAG's "
               f"tool (what the hand wields), taken as rigid") if held else ""
        raise GroundError(f"video {psag.video!r}: the PSAG has no actuated node: it has no material (no deformable "
                          f"node){why}; there is nothing to ground")
    touching = {n for c in psag.contacts for n in (c.src, c.dst) if {c.src, c.dst} & mat} - mat
    wield = wielders(psag)
    out = []
    for n in sorted(touching):
        t = psag.tracks.get(n)
        if t is None or t.deformable or t.category in TABLE_CATEGORIES or not (t.is_hand or t.role == "tool"):
            continue
        if n in wield:
            continue
        if _moves(t.smoothed(sigma_frames), moving_m):
            out.append(n)
    if not out:
        raise GroundError(f"video {psag.video!r}: the PSAG has no actuated node (no hand or rigid tool that touches "
                          f"material and moves more than {moving_m} m; a hand that wields a tool acts through it); "
                          f"there is nothing to ground")
    return out


def reference_poses(psag: Psag, node: str, times: np.ndarray, sigma_frames: float) -> np.ndarray:
    """(len(times), 4, 4) reference world poses of `node` (its smoothed track).

    Its pose in its receptacle's frame is its world pose: a receptacle the twin moves is placed by
    its own world track, and one the twin holds still has a single frame over the video, a fixed
    placement of the world's. Re-expressing the node frame by frame through a still receptacle's
    per-frame fits would only add their errors to the node's motion (a near-square board's fit
    turns by quarter turns from frame to frame, and would spin the knife with it)."""
    t = psag.tracks[node].smoothed(sigma_frames)
    return np.stack([t.pose_at(x) for x in times])


def twists_from_poses(P: np.ndarray, dt: float) -> np.ndarray:
    """(K, 6) twists carrying P[k] onto P[k + 1] in dt (v of the origin, omega; world)."""
    v = (P[1:, :3, 3] - P[:-1, :3, 3]) / dt
    w = Rotation.from_matrix(np.einsum("nij,nkj->nik", P[1:, :3, :3], P[:-1, :3, :3])).as_rotvec() / dt
    return np.concatenate([v, w], axis=1)


def limit_speed(tw: np.ndarray, radius: float, dx: float, dt_substep: float) -> tuple[np.ndarray, int]:
    """Twists scaled down where a point `radius` from the origin would move more than the engine's
    stable 0.3 cells per substep; returns them and how many were limited."""
    vmax = MAX_CELLS_PER_SUBSTEP * dx / dt_substep
    speed = np.linalg.norm(tw[..., :3], axis=-1) + np.linalg.norm(tw[..., 3:], axis=-1) * radius
    f = np.minimum(1.0, vmax / np.maximum(speed, 1e-12))
    return tw * f[..., None], int(np.sum(f < 1.0))
