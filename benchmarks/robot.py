"""Real-time factor of the robot station and its MPM co-simulation (sim seconds per wall second).

Three parts are timed in the same run, so each is a ratio against references measured alongside:
  drake   the Drake station alone (two arms, controllers, sensors) holding still, per scenario
  mpm     the MPM world alone driving the rolling pin along the press-and-stroke path
          (the twin plan; needs no Drake, so it also runs on the GPU image: --mpm-only --device cuda:0)
  cosim   the arm executing that plan in co-simulation with the MPM block (hybrid control)
The co-simulation's overhead is its wall time over the sum of the two sides' wall times.

    .venv/bin/python benchmarks/robot.py                    # CPU, writes reports/bench/robot.{json,md}
    python benchmarks/robot.py --mpm-only --device cuda:0   # MPM side only (no Drake on the GPU image)
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from psag.robot.config import RobotConfig, load_robot_config  # noqa: E402
from psag.robot.press_stroke import PressStroke, execute, twin_plan  # noqa: E402
from psag.robot.scenario import list_scenarios, load_scenario  # noqa: E402


def bench_drake(cfg, seconds: float, repeat: int) -> dict:
    from psag.robot.rollout import run_rollout
    out = {}
    for name in list_scenarios():
        wall = min(run_rollout(load_scenario(name), cfg, seconds, progress=False).wall_time for _ in range(repeat))
        out[name] = {"sim_s": seconds, "wall_s": round(wall, 3), "rtf": round(seconds / wall, 4)}
    return out


def bench_mpm(cfg, ps, device: str, repeat: int) -> tuple[dict, object]:
    sc = load_scenario("roll_dough")
    walls = []
    for _ in range(repeat):
        plan, raw = twin_plan(ps, sc, cfg, sc.arm("right").start.quat, device=device, progress=True)
        walls.append(raw["wall_s"])
    wall = min(walls)
    return {"device": device, "sim_s": ps.duration, "wall_s": round(wall, 3), "wall_all_s": [round(w, 3) for w in walls],
            "rtf": round(ps.duration / wall, 4), "substeps_per_exchange": raw["substeps"],
            "particles": raw["n_particles"], "grid_res": ps.res}, plan


def bench_cosim(cfg, ps, plan, repeat: int) -> dict:
    sc = load_scenario("roll_dough")
    runs = [execute(ps, sc, cfg, plan, E=ps.E * 1.5, progress=True) for _ in range(repeat)]
    walls = [r.wall_time for r in runs]
    wall = min(walls)
    return {"sim_s": ps.duration, "wall_s": round(wall, 3), "wall_all_s": [round(w, 3) for w in walls],
            "rtf": round(ps.duration / wall, 4), "substeps_per_exchange": runs[0].mpm_substeps}


def markdown(res: dict) -> str:
    lines = ["# Robot station and co-simulation: real-time factor", "",
             f"Measured {res['when']} on {res['machine']} ({res['cpus']} CPU cores, shared with other work: "
             "expect run-to-run spread of tens of percent; the fastest of the repeats is reported). "
             "RTF = simulated seconds per wall-clock second.",
             f"Command: `{res['command']}`. One-minute load average {res['load_avg_start']} at the start and "
             f"{res['load_avg_end']} at the end (2 cores: above 2, the parts share the CPU with others' work and "
             "every RTF here is pessimistic).", "",
             f"Exchange period (Drake <-> MPM, controller): {res['control_dt'] * 1e3:.1f} ms; Drake plant step "
             f"{res['plant_dt'] * 1e3:.1f} ms.", ""]
    if "drake" in res:
        lines += ["## Drake station alone (hold still, 1 s)", "", "| scenario | wall [s] | RTF |", "|---|---|---|"]
        lines += [f"| {k} | {v['wall_s']} | {v['rtf']} |" for k, v in res["drake"].items()]
        lines.append("")
    m = res["mpm"]
    lines += ["## Press-and-stroke on an elastic block", "",
              f"Grid {m['grid_res']} cells along x, {m['particles']} particles, {m['substeps_per_exchange']} MPM substeps "
              f"per exchange, {m['sim_s']} s simulated.", "",
              "| part | device | wall [s] | RTF |", "|---|---|---|---|",
              f"| MPM world alone (twin plan) | {m['device']} | {m['wall_s']} | {m['rtf']} |"]
    if "cosim" in res:
        c = res["cosim"]
        lines.append(f"| co-simulation (arm + MPM, hybrid control) | cpu | {c['wall_s']} | {c['rtf']} |")
        lines += ["", f"Co-simulation wall time over (MPM alone + Drake alone for the same duration): "
                      f"{res['cosim_overhead']:.2f}."]
    lines += ["", "## Not run here", "",
              "- The MPM side on GPU: this machine has no GPU, and GPU time was reserved for the engine's own "
              "benchmarks. The GPU image has no Drake, so only the MPM side can run there: "
              "`python benchmarks/robot.py --mpm-only --device cuda:0` (needs warp, which the image lacks; "
              "see FACTS.md on carrying a wheel).",
              "- Co-simulation on GPU (Drake on the CPU, MPM on the GPU in one process) needs a machine with both.", ""]
    return "\n".join(lines)


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="cpu")
    p.add_argument("--mpm-only", action="store_true", help="time the MPM side only (no Drake needed)")
    p.add_argument("--drake-seconds", type=float, default=1.0)
    p.add_argument("--repeat", type=int, default=2, help="runs per part; the fastest is reported")
    p.add_argument("--out", default="reports/bench")
    args = p.parse_args(argv)
    try:
        cfg = load_robot_config("params.yaml")
    except Exception:  # the GPU image may lack psag.config's inputs; the defaults mirror params.yaml
        cfg = RobotConfig()
    ps = PressStroke()
    res = {"when": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "machine": platform.node() or platform.machine(),
           "cpus": os.cpu_count(), "command": "python benchmarks/robot.py " + " ".join(argv or sys.argv[1:]),
           "control_dt": cfg.control_dt, "plant_dt": cfg.plant_dt, "load_avg_start": round(os.getloadavg()[0], 2)}
    res["mpm"], plan = bench_mpm(cfg, ps, args.device, args.repeat)
    if not args.mpm_only:
        res["drake"] = bench_drake(cfg, args.drake_seconds, args.repeat)
        res["cosim"] = bench_cosim(cfg, ps, plan, args.repeat)
        drake_rtf = res["drake"]["roll_dough"]["rtf"]
        res["cosim_overhead"] = res["cosim"]["wall_s"] / (res["mpm"]["wall_s"] + ps.duration / drake_rtf)
    res["load_avg_end"] = round(os.getloadavg()[0], 2)
    tag = "" if not args.mpm_only else f"_mpm_{args.device.replace(':', '')}"
    os.makedirs(args.out, exist_ok=True)
    try:
        from psag.contracts import write_text
    except ImportError:  # the GPU image lacks zarr/pyarrow: plain writes there
        def write_text(path, text):
            with open(path, "w") as f:
                f.write(text)
    write_text(os.path.join(args.out, f"robot{tag}.json"), json.dumps(res, indent=2))
    if not args.mpm_only:
        write_text(os.path.join(args.out, "robot.md"), markdown(res))
    print(json.dumps(res, indent=2))
    return res


if __name__ == "__main__":
    main()
