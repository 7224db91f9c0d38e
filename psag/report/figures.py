"""The report's own pictures, across videos (the per-video ones are the stages'): the depth stage's
error before and after per video, and the Eq. 1 total loss of every grounded video over its steps."""
from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from psag.contracts import atomic_path  # noqa: E402


def _save(fig, path: pathlib.Path) -> pathlib.Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=90, metadata={"Software": None})  # no version stamp: same bytes
    plt.close(fig)
    return path


def depth_bars(rows: list[dict], path: pathlib.Path) -> pathlib.Path:
    """rows: psag.report.plots.depth_rows (one per video)."""
    metrics = [("abs_rel", "AbsRel (lower is better)"), ("temporal_consistency", "temporal inconsistency")]
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.6 * len(metrics), 0.45 * len(rows) + 1.6), squeeze=False)
    y = np.arange(len(rows))
    for ax, (key, title) in zip(axes[0], metrics):
        ax.barh(y - 0.2, [r[f"{key}_before"] for r in rows], 0.4, label="before (perceived)", color="#bbbbbb")
        ax.barh(y + 0.2, [r[f"{key}_after"] for r in rows], 0.4, label="after the depth stage", color="#3b75af")
        ax.set_yticks(y, [r["video"] for r in rows], fontsize=8)
        ax.invert_yaxis()
        ax.set_title(title, fontsize=9)
        ax.tick_params(axis="x", labelsize=8)
    axes[0][0].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return _save(fig, path)


def loss_overview(curves: dict[str, list[dict]], path: pathlib.Path) -> pathlib.Path:
    """curves: video -> psag.report.plots.loss_rows; total loss over the Adam steps, one line a video."""
    fig, ax = plt.subplots(figsize=(6.0, 3.2))
    for video, rows in sorted(curves.items()):
        ax.plot([r["step"] for r in rows], [r["total"] for r in rows], marker=".", label=video)
    ax.set_xlabel("step (subtasks one after another)", fontsize=8)
    ax.set_ylabel("Eq. 1 total", fontsize=8)
    ax.set_yscale("symlog", linthresh=1e-3)
    ax.tick_params(labelsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)
