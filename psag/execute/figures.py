"""Pictures of one method on one trial: the tool's path (planned and done) and the forces over time,
with the force-limit stop marked; in the side view, where a scene is given, the material at the start
and at the end, the supports' tops and the tool's lowest point (its edge, its rim), so the depth the
tool reached can be read against the object's height and the board; a summary chart of the statuses
per method."""
from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from psag.contracts.atomic import atomic_path  # noqa: E402


def _save(fig, path: pathlib.Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100, metadata={"Software": None})
    plt.close(fig)


def trial_picture(res, arm: str, obs: dict, status: dict, path: pathlib.Path, scene: dict | None = None) -> None:
    """`scene` (optional): x0, x ((N,3) material at the start and the end), supports (name -> top z),
    tool_low ((T,) the tool's lowest z per rollout sample)."""
    lg = res.arms[arm]
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8))
    stop = next((r for r in res.stops.values() if r.stopped), None)
    for a, (i, j, lab) in zip(ax[:2], ((0, 2, "x-z (side)"), (0, 1, "x-y (top)"))):
        if scene is not None and len(scene.get("x0", ())):
            a.scatter(scene["x0"][:, i], scene["x0"][:, j], s=1, color="0.8", label="material, start")
            a.scatter(scene["x"][:, i], scene["x"][:, j], s=1, color="tab:olive", alpha=0.5, label="material, end")
        if scene is not None and j == 2:
            for k, (name, z) in enumerate(sorted((scene.get("supports") or {}).items())):
                a.axhline(z, color="tab:brown", lw=0.8, ls="-.", label="support tops" if k == 0 else None)
            if scene.get("tool_low") is not None and len(lg.t):
                a.plot(lg.tool_pos[:, i], scene["tool_low"], color="tab:purple", lw=1, label="tool's lowest point")
        if lg.p_sim is not None and len(lg.t):
            a.plot(lg.p_sim[:, i], lg.p_sim[:, j], "--", color="0.5", label="planned p_sim")
            a.plot(lg.p_cmd[:, i], lg.p_cmd[:, j], ":", color="tab:orange", label="commanded p_cmd")
            a.plot(lg.tool_pos[:, i], lg.tool_pos[:, j], color="tab:blue", label="tool")
            if stop is not None:
                k = int(np.searchsorted(lg.t, stop.time))
                k = min(k, len(lg.t) - 1)
                a.plot(lg.tool_pos[k, i], lg.tool_pos[k, j], "rx", ms=10, label="force-limit stop")
        a.set_title(f"tool path, {lab} [m]")
        a.set_aspect("equal", adjustable="datalim")
    ax[0].legend(fontsize=7)
    a = ax[2]
    if lg.wrench_measured is not None and len(lg.t):
        a.plot(lg.t, np.linalg.norm(lg.wrench_measured[:, :3], axis=1), color="tab:blue", label="|f| sensor")
        a.plot(lg.t, np.linalg.norm(lg.f_sim, axis=1), "--", color="0.5", label="|f_sim| planned")
    if obs["time"]:
        a.plot(obs["time"], obs["support_force_N"], color="tab:brown", lw=0.8, label="support force")
        c = np.array(obs["tool_contact"], float)
        a.fill_between(obs["time"], 0, c * max(1.0, a.get_ylim()[1]) * 0.05, color="tab:green", alpha=0.4,
                       label="tool in contact")
    if stop is not None:
        a.axvline(stop.time, color="r", ls="--", label=f"stop ({stop.limit:.0f} N)")
    a.set_xlabel("t [s]")
    a.set_ylabel("N")
    a.legend(fontsize=7)
    fig.suptitle(f"{status['trial']} / {status['method']}: {status['status']}"
                 f" ({status['control']}, k2 = {status['k2']:g} m/N)", fontsize=10)
    fig.tight_layout()
    _save(fig, path)


def status_chart(counts: dict[str, dict[str, int]], path: pathlib.Path) -> None:
    """Stacked bars: per method, how many trials ended in each status."""
    methods = sorted(counts)
    statuses = sorted({s for c in counts.values() for s in c})
    fig, ax = plt.subplots(figsize=(1.2 * len(methods) + 3, 3.5))
    bottom = np.zeros(len(methods))
    for s in statuses:
        v = np.array([counts[m].get(s, 0) for m in methods], float)
        ax.bar(methods, v, bottom=bottom, label=s)
        bottom += v
    ax.set_ylabel("trials")
    ax.set_title("execute: how each method's trials ended")
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, path)
