"""Pictures of one grounded video: the loss terms over the iterations of each optimized subtask, and
the tool's force over time in the twin against the corpus's recorded wrench."""
from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from psag.contracts import atomic_path  # noqa: E402

TERMS = ("total", "C", "separation", "D", "E")


def _save(fig, path: pathlib.Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100, metadata={"Software": None})
    plt.close(fig)


def loss_curves(history: list[dict], video: str, path: pathlib.Path) -> None:
    subs = sorted({h["subtask"] for h in history if h["iteration"] > 0 or h["grad_norm"] is not None})
    fig, axes = plt.subplots(1, len(TERMS), figsize=(3.0 * len(TERMS), 2.8))
    for ax, term in zip(axes, TERMS):
        for s in subs:
            rows = [h for h in history if h["subtask"] == s]
            ax.plot([h["iteration"] for h in rows], [h[term] for h in rows], marker="o", ms=3, label=f"subtask {s}")
        ax.set_title(term)
        ax.set_xlabel("iteration")
    if subs:
        axes[0].legend(fontsize=7)
    fig.suptitle(f"{video}: Eq. 1 terms per optimized subtask")
    fig.tight_layout()
    _save(fig, path)


def force_over_time(times: np.ndarray, twin_force: dict[str, np.ndarray], truth: dict[str, tuple[np.ndarray, np.ndarray]],
                    video: str, path: pathlib.Path) -> None:
    """twin_force: node -> (K,) |F| per action step; truth: corpus collider -> (t, |F|) per frame."""
    fig, ax = plt.subplots(figsize=(6.5, 3.0))
    for n, f in twin_force.items():
        ax.step(times[1:], f, where="pre", label=f"twin {n}")
    for n, (t, f) in truth.items():
        ax.plot(t, f, "k--", lw=1, label=f"corpus {n}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("|force| of the material on the tool (N)")
    ax.legend(fontsize=7)
    ax.set_title(f"{video}: tool force")
    fig.tight_layout()
    _save(fig, path)
