"""Scripted demonstrations: key poses of each tool over the clip, and the twists that follow them.

A script turns the scene spec's `script` entry into keyframes (time in s, 4x4 pose) for its tool.
The first `approach` fraction of the clip holds the tool still while the hand reaches and closes
on it. `twist_towards` gives the world-frame twist (v of the tool origin, omega) that carries the
tool's current pose to the next target in one action step, so the tool follows the plan without
drift whatever the engine's integration error.

Any script may end with `pull: {hand, offset, share}`: a holding hand (a kinematic collider that
grips what it holds) pulls it by `offset` (m, world) over the last `share` of the clip, after the
tool's own motion has finished; e.g. the avocado's halves are pulled apart off the pit once the
knife has gone round it and out, as a person does.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from psag.corpus.errors import CorpusError
from psag.corpus.scene import SceneSpec
from psag.geometry import pose_matrix


def _interpolate(times: np.ndarray, poses: np.ndarray, t: float) -> np.ndarray:
    """Pose at time t: smoothstep in position and slerp in rotation between keyframes (held
    before the first and after the last)."""
    t = float(np.clip(t, times[0], times[-1]))
    k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2))
    t0, t1 = times[k], times[k + 1]
    a = 0.0 if t1 <= t0 else (t - t0) / (t1 - t0)
    s = a * a * (3 - 2 * a)
    A, B = poses[k], poses[k + 1]
    rots = Rotation.from_matrix(np.stack([A[:3, :3], B[:3, :3]]))
    T = np.eye(4)
    T[:3, :3] = Slerp([0, 1], rots)([s]).as_matrix()[0]
    T[:3, 3] = (1 - s) * A[:3, 3] + s * B[:3, 3]
    return T


@dataclass
class Plan:
    tool: str
    times: np.ndarray             # (K,) s
    poses: np.ndarray             # (K,4,4)
    approach_end: float           # s
    phases: list[tuple[str, float, float]]   # (label, t0, t1) in s
    # other kinematic colliders the script moves (a holding hand): name -> (times, poses)
    others: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)

    @property
    def movers(self) -> list[str]:
        return [self.tool, *self.others]

    def pose_at(self, t: float, name: str | None = None) -> np.ndarray:
        """Pose of the tool (or of the moved collider `name`) at time t."""
        if name is None or name == self.tool:
            return _interpolate(self.times, self.poses, t)
        times, poses = self.others[name]
        return _interpolate(times, poses, t)


def twist_towards(current: np.ndarray, target: np.ndarray, duration: float) -> np.ndarray:
    """(vx, vy, vz, wx, wy, wz) moving `current` onto `target` in `duration` seconds."""
    v = (target[:3, 3] - current[:3, 3]) / duration
    w = Rotation.from_matrix(target[:3, :3] @ current[:3, :3].T).as_rotvec() / duration
    return np.concatenate([v, w])


def _rot_about(T: np.ndarray, center, axis, angle: float) -> np.ndarray:
    R = np.eye(4)
    R[:3, :3] = Rotation.from_rotvec(np.asarray(axis, float) / np.linalg.norm(axis) * angle).as_matrix()
    c = np.asarray(center, float)
    R[:3, 3] = c - R[:3, :3] @ c
    return R @ T


def _shifted(T: np.ndarray, d) -> np.ndarray:
    out = T.copy()
    out[:3, 3] += np.asarray(d, float)
    return out


def _frames(segments: list[tuple[str, float, list[np.ndarray]]], start: np.ndarray, t_start: float, t_end: float):
    """Keyframes from segments (label, relative duration, poses spread evenly over it)."""
    total = sum(w for _, w, _ in segments)
    times, poses, phases = [0.0, t_start], [start, start], [("approach", 0.0, t_start)]
    t = t_start
    for label, w, seg in segments:
        dur = (t_end - t_start) * w / total
        for j, P in enumerate(seg):
            times.append(t + dur * (j + 1) / len(seg))
            poses.append(P)
        phases.append((label, t, t + dur))
        t += dur
    return np.array(times), np.stack(poses), phases


def _cut(spec: SceneSpec, p: dict, start: np.ndarray, t0: float, t1: float):
    """Saw down through the object to the board, push the cut piece aside, lift."""
    bottom_z = float(p["bottom_z"])
    amp, strokes = float(p.get("saw_amplitude", 0.012)), int(p.get("strokes", 3))
    down = start[:3, 3][2] - bottom_z
    saw = []
    along = start[:3, 0]                     # saw along the blade's length (the tool's local x)
    for k in range(1, 2 * strokes + 1):
        f = k / (2 * strokes)
        side = amp * (1 if k % 2 else -1) if k < 2 * strokes else 0.0
        saw.append(_shifted(start, side * along + np.array([0, 0, -down * f])))
    low = saw[-1]
    pushed = _shifted(low, np.asarray(p.get("push", (0.0, 0.0, 0.0)), float))
    segs = [("cut", 0.7, saw), ("push", 0.12, [pushed]), ("lift", 0.18, [_shifted(pushed, (0, 0, float(p.get("lift", 0.05))))])]
    return _frames(segs, start, t0, t1)


def _orbit(spec: SceneSpec, p: dict, start: np.ndarray, t0: float, t1: float):
    """Stab the knife down to `insert_z` (its tip at the pit), circle the pit once edge first in the
    blade's plane, lift out."""
    center = np.asarray(p["center"], float)
    axis = np.asarray(p.get("axis", (0, 1, 0)), float)
    at_pit = _shifted(start, (0, 0, float(p["insert_z"]) - start[2, 3]))
    turns = [_rot_about(at_pit, center, axis, np.radians(a)) for a in np.arange(15, 361, 15)]
    if "pit_axes" in p:   # an egg-shaped pit (semi-axes along x and z): keep the tip's gap to it
        a, b = (float(v) for v in p["pit_axes"])
        top = b
        for k, T in enumerate(turns):
            u = T[:3, 3] - center
            u /= np.linalg.norm(u)
            r = 1.0 / np.sqrt((u[0] / a) ** 2 + (u[2] / b) ** 2)
            turns[k] = _shifted(T, (r - top) * u)
    segs = [("insert", 0.18, [at_pit]), ("circle", 0.67, turns), ("lift", 0.15, [start])]
    return _frames(segs, start, t0, t1)


def _pour(spec: SceneSpec, p: dict, start: np.ndarray, t0: float, t1: float):
    """Carry the carton's lip over the cup, tilt about the lip, hold while it empties."""
    over = start.copy()
    over[:3, 3] = np.asarray(p["lip_over_cup"], float)
    angle = np.radians(float(p.get("tilt_deg", 125.0)))
    axis = np.asarray(p.get("axis", (0, 1, 0)), float)
    tilt = [_rot_about(over, over[:3, 3], axis, angle * f) for f in (0.35, 0.7, 1.0)]
    segs = [("carry", 0.2, [over]), ("tilt", 0.35, tilt), ("pour", 0.45, [tilt[-1]])]
    return _frames(segs, start, t0, t1)


def _roll(spec: SceneSpec, p: dict, start: np.ndarray, t0: float, t1: float):
    """Press the pin down onto the dough, roll it forth and back (turning as it rolls), lift."""
    r = float(p["radius"])
    press_z = float(p["press_z"])
    L = float(p.get("stroke", 0.05))
    down = _shifted(start, (0, 0, press_z - start[2, 3]))
    seq, pose, segs = [], down, [("press", 0.2, [down])]
    for dxk in (L, -2 * L, L):
        nxt = _rot_about(_shifted(pose, (dxk, 0, 0)), pose[:3, 3] + (dxk, 0, 0), (0, 1, 0), dxk / r)
        segs.append(("roll", 0.22, [nxt]))
        pose = nxt
    segs.append(("lift", 0.14, [_shifted(pose, (0, 0, start[2, 3] - press_z))]))
    return _frames(segs, start, t0, t1)


def _slice(spec: SceneSpec, p: dict, start: np.ndarray, t0: float, t1: float):
    """Lower the wheel to the board beyond the pizza's edge, roll it across, lift."""
    r = float(p["radius"])
    bottom_z = float(p["bottom_z"])
    down = _shifted(start, (0, 0, bottom_z + r - start[2, 3]))
    across = float(p["across"])
    steps = 4
    rolled = [_rot_about(_shifted(down, (across * k / steps, 0, 0)), down[:3, 3] + (across * k / steps, 0, 0),
                         (0, 1, 0), across * k / steps / r) for k in range(1, steps + 1)]
    segs = [("lower", 0.15, [down]), ("slice", 0.7, rolled),
            ("lift", 0.15, [_shifted(rolled[-1], (0, 0, start[2, 3] - down[2, 3]))])]
    return _frames(segs, start, t0, t1)


SCRIPTS = {"cut": _cut, "orbit": _orbit, "pour": _pour, "roll": _roll, "slice": _slice}


def plan(spec: SceneSpec, seconds: float, video: str) -> Plan:
    s = dict(spec.script)
    name, tool = s.pop("name", None), s.pop("tool", None)
    if name not in SCRIPTS:
        raise CorpusError(f"video {video!r}: script.name {name!r} is not one of {sorted(SCRIPTS)}")
    if tool is None or tool not in spec.names(physics="tool"):
        raise CorpusError(f"video {video!r}: script.tool {tool!r} must name a tool object of the scene")
    approach = float(s.pop("approach", 0.2))
    pull = s.pop("pull", None)
    o = spec.object(tool)
    start = pose_matrix(o.pos, o.quat)
    t_end, others = seconds, {}
    if pull is not None:
        hand, offset, share = _pull_params(spec, pull, tool, video)
        t_end = seconds - share * (seconds - approach * seconds)
    try:
        times, poses, phases = SCRIPTS[name](spec, s, start, approach * seconds, t_end)
    except KeyError as exc:
        raise CorpusError(f"video {video!r}: script {name!r} needs parameter {exc}") from None
    if pull is not None:
        H = spec.object(hand).pose
        # the pull ends a little before the clip does, so the last frames show the halves apart
        t_done = t_end + 0.8 * (seconds - t_end)
        P = _shifted(H, offset)
        others[hand] = (np.array([0.0, t_end, t_done, seconds]), np.stack([H, H, P, P]))
        phases.append(("pull", t_end, seconds))
    return Plan(tool, times, poses, approach * seconds, phases, others)


def _pull_params(spec: SceneSpec, pull, tool: str, video: str) -> tuple[str, np.ndarray, float]:
    where = f"video {video!r}: script.pull"
    if not isinstance(pull, dict) or set(pull) - {"hand", "offset", "share"} or "hand" not in pull or "offset" not in pull:
        raise CorpusError(f"{where} must be {{hand: <name>, offset: [x, y, z], share: <fraction>}}, got {pull!r}")
    hand = pull["hand"]
    if hand == tool or hand not in spec.names(physics="tool") or spec.object(hand).kind != "hand" \
            or spec.object(hand).grasps is not None:
        raise CorpusError(f"{where}.hand {hand!r} must name a holding hand (kind hand, physics tool, grasping "
                          f"no tool) other than the script's tool {tool!r}")
    offset = np.asarray(pull["offset"], float)
    share = float(pull.get("share", 0.2))
    if offset.shape != (3,) or not np.all(np.isfinite(offset)):
        raise CorpusError(f"{where}.offset {pull['offset']!r} must be a finite 3-vector (m)")
    if not 0.0 < share < 1.0:
        raise CorpusError(f"{where}.share {share} must lie strictly between 0 and 1")
    return hand, offset, share
