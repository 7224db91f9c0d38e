"""Press-and-stroke demonstration for reports/robot/: the plan from the MPM twin, then the arm
executing it against a 50 % stiffer block under hybrid control (equation 2) and under pure
position control (k2 = 0). Writes a figure, the rollout records (Parquet) and a Meshcat
recording (self-contained HTML), and prints the figures it measured.

    .venv/bin/python -m psag.robot.report [--out reports/robot]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os

import numpy as np

from psag.robot.config import load_robot_config
from psag.robot.press_stroke import PressStroke, execute, twin_plan
from psag.robot.records import write_rollout
from psag.robot.scenario import load_scenario

STIFFER = 1.5


def summarize(ps: PressStroke, result) -> dict:
    log = result.arms["right"]
    a, b = ps.stroke_window()
    m = (log.t >= a) & (log.t <= b)
    f, fs = log.wrench_measured[m, 2].mean(), log.f_sim[m, 2].mean()
    late = log.t > 0.05
    return {
        "mean_fz_measured_N": round(float(f), 4), "mean_fz_planned_N": round(float(fs), 4),
        "force_error": round(float(abs(f - fs) / fs), 4),
        "max_path_error_xy_mm": round(float(np.abs(log.tool_pos[m, :2] - log.p_sim[m, :2]).max() * 1e3), 3),
        "max_sensor_minus_engine_force_N": round(float(np.abs(log.wrench_measured[late, :3] - log.wrench_engine[late, :3]).max()), 6),
        "wall_s": round(result.wall_time, 2), "real_time_factor": round(result.real_time_factor, 4),
        "mpm_substeps": result.mpm_substeps,
    }


def plot(ps, plan, runs: dict, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    t = plan.t
    ax[0].plot(t, plan.force[:, 2], "k--", label="f_sim (MPM twin, smoothed)")
    for name, r in runs.items():
        log = r.arms["right"]
        ax[0].plot(log.t, log.wrench_measured[:, 2], label=f"sensor, {name}")
    a, b = ps.stroke_window()
    for axis in ax:
        axis.axvspan(a, b, color="0.9", zorder=0)
    ax[0].set_ylabel("normal force on pin fz [N]")
    ax[0].set_title(f"Rolling-pin press and stroke, block {STIFFER:.1f}x stiffer than the twin (grey: stroke window)")
    ax[0].legend(fontsize=8)
    ax[1].plot(t, plan.pos[:, 2] * 1e3, "k--", label="p_sim z")
    for name, r in runs.items():
        log = r.arms["right"]
        ax[1].plot(log.t, log.tool_pos[:, 2] * 1e3, label=f"tool z, {name}")
    ax[1].set_ylabel("pin height [mm]")
    ax[1].legend(fontsize=8)
    ax[2].plot(t, plan.pos[:, 0] * 1e3, "k--", label="p_sim x")
    for name, r in runs.items():
        log = r.arms["right"]
        ax[2].plot(log.t, log.tool_pos[:, 0] * 1e3, label=f"tool x, {name}")
    ax[2].set_ylabel("pin x [mm]")
    ax[2].set_xlabel("time [s]")
    ax[2].legend(fontsize=8)
    fig.tight_layout()
    from psag.contracts import atomic_path
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="reports/robot")
    p.add_argument("--params", default="params.yaml")
    args = p.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    cfg = load_robot_config(args.params)
    sc = load_scenario("roll_dough")
    ps = PressStroke()
    plan, raw = twin_plan(ps, sc, cfg, sc.arm("right").start.quat, progress=True)
    hybrid = execute(ps, sc, cfg, plan, E=ps.E * STIFFER, meshcat_html=os.path.join(args.out, "press_stroke.html"),
                     progress=True)
    position = execute(ps, sc, dataclasses.replace(cfg, k2=(0.0, 0.0, 0.0)), plan, E=ps.E * STIFFER, progress=True)
    write_rollout(hybrid, os.path.join(args.out, "press_stroke_hybrid.parquet"))
    write_rollout(position, os.path.join(args.out, "press_stroke_position.parquet"))
    runs = {f"hybrid k2={cfg.k2[2]:g} m/N": hybrid, "position (k2=0)": position}
    plot(ps, plan, runs, os.path.join(args.out, "press_stroke.png"))
    out = {"hybrid": summarize(ps, hybrid), "position_k2_0": summarize(ps, position),
           "block_E_Pa": ps.E * STIFFER, "twin_E_Pa": ps.E, "particles": int(len(ps.block().points)),
           "grid_res": ps.res}
    from psag.contracts import write_json
    write_json(os.path.join(args.out, "press_stroke.json"), out)
    print(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
