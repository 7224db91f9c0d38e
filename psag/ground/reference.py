"""The PSAG of one video as the grounding stage reads it: node tracks, contacts, subtasks.

A node's reference trajectory is its pose per frame (world; the depth-source PSAG's world is the
table frame, z up, table top at z = 0), smoothed over frames (positions by a local quadratic fit
with Gaussian weights, local_quadratic; rotations by a Gaussian on the rotation vectors about the
first frame's pose) and interpolated in time.
Roles the twin needs are derived from what the PSAG has: a node is a hand by its label, deformable
by the category of its retrieved shape (psag.shapes.library.DEFORMABLE) unless the PSAG's role for
it is `tool` (what the hand wields is rigid in the five tasks), a piece when it has a parent.
"""
from __future__ import annotations

import pathlib
from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation, Slerp

from psag.graph.reader import read_psag
from psag.ground.errors import GroundError
from psag.shapes.library import DEFORMABLE

TABLE_CATEGORIES = frozenset({"table"})


def pose_matrix(pos, quat_wxyz) -> np.ndarray:
    T = np.eye(4)
    q = np.asarray(quat_wxyz, float)
    T[:3, :3] = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
    T[:3, 3] = pos
    return T


def quat_wxyz(R: np.ndarray) -> np.ndarray:
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    q = np.array([w, x, y, z])
    return q if w >= 0 else -q


@dataclass
class Track:
    """One node over the frames it is seen in."""
    node: str
    label: str
    role: str
    parent: str | None
    category: str | None
    shape_index: int | None
    receptacle: str | None
    frames: np.ndarray             # (n,) int
    times: np.ndarray              # (n,) s
    T: np.ndarray                  # (n, 4, 4) world from node frame
    scale: np.ndarray              # (n, 3) extents along the node's axes, m

    @property
    def is_hand(self) -> bool:
        return self.label == "hand"

    @property
    def deformable(self) -> bool:
        """Material by its retrieved category; what the hand wields (role tool) is taken as rigid."""
        return self.category in DEFORMABLE and self.role != "tool"

    @property
    def rigid(self) -> bool:
        return not self.is_hand and not self.deformable

    def smoothed(self, sigma_frames: float) -> "Track":
        if sigma_frames <= 0 or len(self.frames) < 3:
            return self
        x = self.frames.astype(float)
        p = local_quadratic(self.T[:, :3, 3], x, sigma_frames)
        R0 = self.T[0, :3, :3]
        rv = Rotation.from_matrix(np.einsum("ji,njk->nik", R0, self.T[:, :3, :3])).as_rotvec()
        # rotations keep the Gaussian: the fits' orientation noise is the PSAG's largest (a perceived
        # knife turns 1-2 rad/s between action steps where the true one holds still; the quadratic
        # passes 30-60 % more of that), and the tasks' turns are slow next to their strokes
        rv = gaussian_filter1d(_continuous(rv), sigma_frames, axis=0, mode="nearest")
        T = self.T.copy()
        T[:, :3, :3] = R0 @ Rotation.from_rotvec(rv).as_matrix()
        T[:, :3, 3] = p
        return Track(**{**self.__dict__, "T": T})

    def pose_at(self, t: float) -> np.ndarray:
        """World pose at time t: linear in position, slerp in rotation, held outside the seen span."""
        return interp_pose(self.times, self.T, t)

    def scale_at(self, t: float) -> np.ndarray:
        return np.array([np.interp(t, self.times, self.scale[:, a]) for a in range(3)])


def local_quadratic(y: np.ndarray, x: np.ndarray, sigma: float) -> np.ndarray:
    """y (n, d) at x (n,) smoothed by a quadratic fitted about each x with Gaussian weights of std
    sigma (a Savitzky-Golay filter of Gaussian window, on uneven samples too).

    A Gaussian average flattens a turning point by about sigma^2 / 2 times its curvature: the
    bottom of a knife's stroke, which decides whether the cut goes through, rose 1 cm at sigma = 2
    frames (ci cutting_vegetable, ground-truth perception: the reference replay then cut one piece
    of two). The quadratic keeps a turning point unbiased to second order; it averages noise
    somewhat less (white noise keeps 0.49 of its std at sigma = 2, against the Gaussian's 0.37)."""
    out = np.empty_like(y, dtype=float)
    for i in range(len(x)):
        u = (x - x[i]) / sigma
        w = np.exp(-0.5 * u * u)
        A = np.stack([np.ones_like(u), u, u * u], 1)
        M = (A * w[:, None]).T @ A
        coef = np.linalg.lstsq(M, (A * w[:, None]).T @ y, rcond=None)[0]
        out[i] = coef[0]
    return out


FLIPS = [np.diag(d) for d in ((1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1))]


def without_flips(track: Track, centre: np.ndarray, length: float = 0.05) -> Track:
    """A rigid node's poses are fitted up to the half turns of its box about the box's axes (a knife
    fits as well edge up as edge down); frame by frame, the equivalent placement closest to the
    previous frame's (rotation angle, plus displacement / `length`) is kept. `centre`: the box
    centre in the node frame, about which the half turns act."""
    T = track.T.copy()
    turns = []
    for D in FLIPS:
        F = np.eye(4)
        F[:3, :3] = D
        F[:3, 3] = centre - D @ centre
        turns.append(F)
    for i in range(1, len(T)):
        cands = [T[i] @ F for F in turns]
        cost = [np.linalg.norm(Rotation.from_matrix(C[:3, :3] @ T[i - 1, :3, :3].T).as_rotvec())
                + np.linalg.norm(C[:3, 3] - T[i - 1, :3, 3]) / length for C in cands]
        T[i] = cands[int(np.argmin(cost))]
    return Track(**{**track.__dict__, "T": T})


def interp_pose(times: np.ndarray, T: np.ndarray, t: float) -> np.ndarray:
    """Pose at time t between poses T (n, 4, 4) at `times`: linear in position, slerp in rotation,
    held outside [times[0], times[-1]]."""
    if len(times) == 1:
        return T[0].copy()
    t = float(np.clip(t, times[0], times[-1]))
    k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2))
    t0, t1 = times[k], times[k + 1]
    a = 0.0 if t1 <= t0 else (t - t0) / (t1 - t0)
    out = np.eye(4)
    out[:3, :3] = Slerp([0, 1], Rotation.from_matrix(T[k:k + 2, :3, :3]))([a]).as_matrix()[0]
    out[:3, 3] = (1 - a) * T[k, :3, 3] + a * T[k + 1, :3, 3]
    return out


def _continuous(rv: np.ndarray) -> np.ndarray:
    """Rotation vectors without jumps of 2 pi between neighbours (each picks the equivalent closest
    to its predecessor)."""
    out = rv.copy()
    for i in range(1, len(out)):
        r = out[i]
        n = np.linalg.norm(r)
        if n < 1e-9:
            continue
        alt = r - 2 * np.pi * r / n
        if np.linalg.norm(alt - out[i - 1]) < np.linalg.norm(r - out[i - 1]):
            out[i] = alt
    return out


@dataclass
class Contact:
    frame: int
    src: str
    dst: str
    points: np.ndarray             # (k, 3) contact region on dst, world
    normal: np.ndarray | None


@dataclass
class Subtask:
    index: int
    start_frame: int
    end_frame: int
    t_start: float
    t_end: float
    label: str
    trigger: str
    src: str | None
    dst: str | None
    goal_frame: int | None
    goal_contacts: list[tuple[str, str]]


@dataclass
class Psag:
    video: str
    times: np.ndarray                          # (n_frames,) s
    tracks: dict[str, Track]
    contacts: list[Contact]
    splits: list[tuple[int, str, str]]         # (frame, parent, child)
    subtasks: list[Subtask]
    tables: dict = field(default_factory=dict, repr=False)   # the pyarrow tables as read

    def contacts_at(self, frame: int) -> list[Contact]:
        return [c for c in self.contacts if c.frame == frame]

    def children(self, node: str) -> list[str]:
        return sorted(n for n, t in self.tracks.items() if t.parent == node)


def load_psag(folder: pathlib.Path, video: str) -> Psag:
    """Nodes, edges and subtasks of data/graph/<video>/ (or any folder of those three files)."""
    folder = pathlib.Path(folder)
    missing = [f for f in ("nodes.parquet", "edges.parquet", "subtasks.parquet") if not (folder / f).is_file()]
    if missing:
        raise GroundError(f"video {video!r}: the PSAG in {folder} lacks {', '.join(missing)}; run the graph stage")
    nodes, edges, subtasks = read_psag(folder)
    rows = nodes.to_pylist()
    if not rows:
        raise GroundError(f"video {video!r}: the PSAG has no nodes")
    n_frames = max(r["frame"] for r in rows) + 1
    times = np.zeros(n_frames)
    for r in rows:
        times[r["frame"]] = r["time"]
    by_node: dict[str, list[dict]] = {}
    for r in rows:
        by_node.setdefault(r["node"], []).append(r)
    tracks = {}
    for n, rs in sorted(by_node.items()):
        rs.sort(key=lambda r: r["frame"])
        T = np.stack([pose_matrix(r["pos_world"], r["quat_world"]) for r in rs])
        first = rs[0]
        tracks[n] = Track(n, first["label"], first["role"], first["parent"], first["shape_category"],
                          first["shape_index"], first["receptacle"], np.array([r["frame"] for r in rs]),
                          np.array([r["time"] for r in rs]), T, np.array([r["scale"] for r in rs], float))
    contacts, splits = [], []
    for e in edges.to_pylist():
        if e["relation"] == "split":
            splits.append((e["frame"], e["src"], e["dst"]))
        elif e["relation"] == "contact" and e["contact"]:
            pts = np.asarray(e["contact_points"] or [e["closest_dst"]], float).reshape(-1, 3)
            contacts.append(Contact(e["frame"], e["src"], e["dst"], pts,
                                    np.asarray(e["contact_normal"]) if e["contact_normal"] else None))
    subs = [Subtask(s["subtask"], s["start_frame"], s["end_frame"], s["t_start"], s["t_end"], s["label"], s["trigger"],
                    s["src"], s["dst"], s["goal_frame"], [tuple(p) for p in (s["goal_contacts"] or [])])
            for s in sorted(subtasks.to_pylist(), key=lambda s: s["subtask"])]
    if not subs:
        subs = [Subtask(0, 0, n_frames, float(times[0]), float(times[-1]), "all", "start", None, None, None, [])]
    return Psag(video, times, tracks, contacts, splits, subs, dict(nodes=nodes, edges=edges, subtasks=subtasks))
