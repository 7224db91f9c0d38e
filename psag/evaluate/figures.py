"""Pictures of Table I: success bars per task and method with their Wilson intervals and the paper's
rates as ticks, and the failures stacked by cause per method."""
from __future__ import annotations

import pathlib

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from psag.contracts.atomic import atomic_path  # noqa: E402
from psag.evaluate.config import TASKS  # noqa: E402
from psag.evaluate.table import LABELS, PAPER, TASK_LABELS  # noqa: E402

COLORS = plt.get_cmap("tab10")


def _save(fig, path: pathlib.Path) -> pathlib.Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100, metadata={"Software": None})
    plt.close(fig)
    return path


def success_bars(table: dict, path: pathlib.Path) -> pathlib.Path:
    tasks, methods = table["tasks"], table["methods"]
    fig, ax = plt.subplots(figsize=(max(8, 1.9 * len(tasks) + 2), 4.5))
    width = 0.8 / max(len(methods), 1)
    for j, m in enumerate(methods):
        x = np.arange(len(tasks)) + (j - (len(methods) - 1) / 2) * width
        r = [table["rates"][m][t] for t in tasks]
        y = np.array([100 * (c["rate"] or 0) for c in r])
        err = np.array([[100 * ((c["rate"] or 0) - c["lo"]), 100 * (c["hi"] - (c["rate"] or 0))] for c in r]).T
        n = table["rates"][m]["all"]["n"]
        ax.bar(x, y, width, yerr=err, capsize=2, color=COLORS(j % 10), ecolor="0.35",
               label=f"{LABELS.get(m, m)} ({n} trials)")
        if m in PAPER:
            ax.scatter(x, [PAPER[m][TASKS.index(t)] for t in tasks], marker="D", s=22, facecolor="white",
                       edgecolor="k", zorder=3, label="the paper's rate" if j == 0 else None)
    ax.set_xticks(np.arange(len(tasks)), [TASK_LABELS[t] for t in tasks])
    ax.set_ylim(0, 105)
    ax.set_ylabel("success (%)")
    ax.set_title("Success per task and method: 95 % Wilson intervals, diamonds the paper's Table I", fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    return _save(fig, path)


def failure_bars(table: dict, path: pathlib.Path) -> pathlib.Path:
    methods = table["methods"]
    causes = sorted({c for m in methods for c in table["failures"][m]["all"]})
    fig, ax = plt.subplots(figsize=(max(6, 1.1 * len(methods) + 2), 4))
    bottom = np.zeros(len(methods))
    for k, c in enumerate(causes):
        v = np.array([table["failures"][m]["all"].get(c, 0) for m in methods], float)
        ax.bar(np.arange(len(methods)), v, 0.6, bottom=bottom, color=COLORS(k % 10), label=c)
        bottom += v
    ax.set_xticks(np.arange(len(methods)), [LABELS.get(m, m) for m in methods], rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("failed trials (all tasks)")
    ax.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    ax.set_title("Failures by cause")
    if causes:
        ax.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)
