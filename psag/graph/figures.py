"""Pictures of a graph: nodes and contact edges drawn over the video at key frames, and a contact timeline."""
from __future__ import annotations

import pathlib

import cv2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from psag.contracts import ROLES
from psag.contracts import atomic_path  # noqa: E402
from psag.graph.build import Graph  # noqa: E402
from psag.graph.points import Observation  # noqa: E402


def read_video(path: pathlib.Path) -> list[np.ndarray]:
    cap, frames = cv2.VideoCapture(str(path)), []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        frames.append(f[..., ::-1])
    cap.release()
    return frames


def _project(p: np.ndarray, K: np.ndarray, world_from_camera: np.ndarray) -> tuple[float, float]:
    T = np.linalg.inv(world_from_camera)
    c = T[:3, :3] @ p + T[:3, 3]
    return float(K[0, 0] * c[0] / c[2] + K[0, 2]), float(K[1, 1] * c[1] / c[2] + K[1, 2])


def key_frames(g: Graph, k: int) -> list[int]:
    starts = [s.start for s in g.subtasks]
    if len(starts) >= k:
        return [starts[i] for i in np.linspace(0, len(starts) - 1, k).astype(int)]
    return sorted(set(starts) | set(np.linspace(0, len(g.times) - 1, k).astype(int).tolist()))[:max(k, len(starts))]


def graph_over_frames(g: Graph, obs: Observation, rgb: list[np.ndarray], frames: list[int], path: pathlib.Path) -> None:
    fig, axes = plt.subplots(1, len(frames), figsize=(4.2 * len(frames), 3.6))
    axes = np.atleast_1d(axes)
    colors = dict(zip(ROLES, ("tab:orange", "tab:blue", "tab:green", "tab:purple", "tab:brown", "tab:gray")))
    for ax, t in zip(axes, frames):
        ax.imshow(rgb[min(t, len(rgb) - 1)]) if rgb else ax.imshow(obs.instance[t])
        uv = {}
        for n, states in g.states.items():
            if t in states:
                uv[n] = _project(states[t].T[:3, 3], obs.K[t], obs.world_from_camera[t])
        for c in g.contacts.get(t, []):
            if c.contact and c.src in uv and c.dst in uv:
                (x0, y0), (x1, y1) = uv[c.src], uv[c.dst]
                ax.plot([x0, x1], [y0, y1], "-", color="yellow", lw=2)
        for n, (x, y) in uv.items():
            role = g.hierarchy.roles[n]
            ax.plot(x, y, "o", color=colors[role], ms=7, mec="k")
            ax.text(x + 2, y - 2, f"{n}\n{g.labels[n]} L{g.hierarchy.levels[n]}", fontsize=6, color="w",
                    bbox=dict(fc=colors[role], alpha=0.6, lw=0, pad=1))
        ax.set_title(f"frame {t} (t={g.times[t]:.2f} s)", fontsize=8)
        ax.axis("off")
    fig.suptitle(f"{g.video}: PSAG (nodes by role, yellow = contact)", fontsize=9)
    fig.tight_layout()
    _save(fig, path)


def contact_timeline(g: Graph, truth: dict[frozenset, set[int]] | None, path: pathlib.Path) -> None:
    est: dict[frozenset, set[int]] = {}
    for t, cs in g.contacts.items():
        for c in cs:
            if c.contact:
                est.setdefault(frozenset((c.src, c.dst)), set()).add(t)
    pairs = sorted(set(est) | set(truth or {}), key=lambda p: sorted(p))
    n = len(g.times)
    fig, ax = plt.subplots(figsize=(7, 0.45 * max(len(pairs), 1) + 1.4))
    for i, p in enumerate(pairs):
        for t in est.get(p, ()):
            ax.add_patch(plt.Rectangle((t, i - 0.35), 1, 0.35, color="tab:blue"))
        for t in (truth or {}).get(p, ()):
            ax.add_patch(plt.Rectangle((t, i), 1, 0.35, color="tab:green", alpha=0.7))
    for s in g.subtasks[1:]:
        ax.axvline(s.start, color="tab:red", ls="--", lw=1)
    ax.set_yticks(range(len(pairs)), [" - ".join(sorted(p)) for p in pairs], fontsize=7)
    ax.set_xlim(0, n)
    ax.set_ylim(-0.6, max(len(pairs), 1) - 0.4)
    ax.set_xlabel("frame")
    ax.set_title(f"{g.video}: contacts (blue estimated, green ground truth; red dashes: subtask starts)", fontsize=8)
    fig.tight_layout()
    _save(fig, path)


def _save(fig, path: pathlib.Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
