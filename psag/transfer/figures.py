"""Pictures of one transferred scene: the fused cloud with the fitted objects, the tool path over the scene."""
from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from psag.contracts.atomic import atomic_path  # noqa: E402

COLORS = plt.get_cmap("tab10")


def _box_edges(o) -> np.ndarray:
    lo, hi = o.box
    c = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    w = c @ o.T[:3, :3].T + o.T[:3, 3]
    pairs = [(i, j) for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1]
    return np.array([[w[i], w[j]] for i, j in pairs])


def _save(fig, path: pathlib.Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)


def scene_picture(view, poses, model, X_tool, anchor, path: pathlib.Path) -> None:
    """Top and side views of the fused cloud (its colours), each fitted object's box and the tool path."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    sub = np.linspace(0, len(model.cloud) - 1, min(len(model.cloud), 20000)).astype(int)
    P, C = model.cloud[sub], model.colors[sub]
    for ax, (i, j), name in zip(axes, ((0, 1), (0, 2)), ("top (x, y)", "side (x, z)")):
        ax.scatter(P[:, i], P[:, j], c=C, s=0.3, linewidths=0)
        for k, o in enumerate(model.objects):
            col = COLORS(k % 10)
            for e in _box_edges(o):
                ax.plot(e[:, i], e[:, j], color=col, lw=1.6 if o is anchor else 0.8)
            ax.text(o.T[i, 3], o.T[j, 3], o.id, color=col, fontsize=7)
        if X_tool is not None:
            ax.plot(X_tool[:, i, 3], X_tool[:, j, 3], "m.-", ms=2, lw=0.8, label="retargeted tool path")
        ax.set_aspect("equal")
        ax.set_title(f"{view.scene}: fused cloud of {len(poses)} cameras, {name}", fontsize=9)
    if X_tool is not None:
        axes[0].legend(fontsize=7, loc="lower right")
    _save(fig, path)


def tool_path_picture(view, poses, program, X_tool, path: pathlib.Path) -> None:
    """The retargeted tool path and the program's tool path drawn into two cameras' colour images."""
    cams = sorted(poses)[:2]
    fig, axes = plt.subplots(1, len(cams), figsize=(6 * len(cams), 4.6), squeeze=False)
    for ax, c in zip(axes[0], cams):
        ax.imshow(view.rgb(c))
        T = np.linalg.inv(poses[c].world_from_camera)
        paths = [(X_tool[:, :3, 3], "m.-", "retargeted tool path (category frame)")]
        paths += [(ap.tool_pose[::10, :3, 3], "c-", f"program: {a} arm's tool frame")
                  for a, ap in sorted(program.arms.items()) if np.ptp(ap.tool_pose[:, :3, 3], 0).max() > 0]
        for pts, style, label in paths:
            pc = pts @ T[:3, :3].T + T[:3, 3]
            uv = pc[:, :2] / pc[:, 2:3] * [view.K[0, 0], view.K[1, 1]] + view.K[:2, 2]
            ax.plot(uv[:, 0], uv[:, 1], style, ms=2, lw=1, label=label)
        ax.set_xlim(0, view.size[0])
        ax.set_ylim(view.size[1], 0)
        ax.set_title(f"{view.scene}: camera {c}", fontsize=9)
        ax.legend(fontsize=7, loc="lower right")
        ax.axis("off")
    _save(fig, path)
