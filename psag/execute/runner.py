"""One method on one trial: its program made, run on the dual-arm station co-simulated with the
trial's MPM world, and recorded.

The tool arm's program (psag.transfer.program.Program) becomes a ToolPlan (tool poses, the force the
material should exert on the tool: minus the program's force on the material, and the method's
contact normal for Eq. 2); the other arm holds its program's start. Every arm starts at its
program's first configuration. A method that makes no program, a pose out of reach, a force-limit
stop or a diverged MPM world is a recorded failure with its cause (status.json), never a raise.
Writes into out_dir: status.json, program/ (the program as the transfer stage writes one),
rollout.parquet, observables.parquet, final_state.npz, world.json, meshcat.html (execute.meshcat).
"""
from __future__ import annotations

import dataclasses
import io
import logging
import pathlib
import time
import zipfile

import numpy as np

from psag.contracts import atomic_path, write_json
from psag.execute.config import ExecuteConfig
from psag.execute.tables import OBSERVABLES, ROLLOUT, rollout_rows
from psag.geometry import quat
from psag.transfer.config import SCENARIOS, TransferConfig

log = logging.getLogger(__name__)
STATUSES = ("completed", "no_program", "unreachable", "diverged", "force_limit", "error")


def write_npz(path: pathlib.Path, **arrays) -> pathlib.Path:
    """An .npz whose bytes depend on the arrays only (numpy's savez stamps the time into the zip)."""
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for name, a in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asanyarray(a), allow_pickle=False)
            z.writestr(zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0)), buf.getvalue())
    return path


def tool_arm(scenario, transfer: TransferConfig) -> tuple[str, str]:
    from psag.transfer.run import robot_tool
    return robot_tool(scenario, transfer)


def tool_plan(arm_program, tool: str, normal: np.ndarray | None, free_axis=None):
    """The ToolPlan of equation 2 from a tool arm's program (times from zero), with the program's
    joints (the posture the controller keeps the arm near) and the tool's free axis, if any."""
    from psag.robot.plan import ToolPlan

    X = arm_program.tool_pose
    quats = np.array([quat(R) for R in X[:, :3, :3]])
    n = None
    if normal is not None:
        n = np.asarray(normal, float).copy()
        if n.shape != (len(X), 3):
            raise ValueError(f"contact_normal has shape {n.shape}, the program {len(X)} steps")
        norm = np.linalg.norm(n, axis=1)
        n[norm > 1e-9] /= norm[norm > 1e-9, None]
        n[norm <= 1e-9] = 0.0
    return ToolPlan(tool, arm_program.t - arm_program.t[0], X[:, :3, 3].copy(), quats, -np.asarray(arm_program.force, float),
                    normal=n, q=np.asarray(arm_program.q, float).copy(),
                    free_axis=None if free_axis is None else tuple(float(v) for v in free_axis))


def _status(out_dir, method, trial, status, cause, control="", k2=0.0, duration=0.0) -> dict:
    s = {"method": method, "trial": trial, "status": status, "cause": cause, "control": control,
         "k2": float(k2), "duration_s": round(float(duration), 6)}
    write_json(pathlib.Path(out_dir) / "status.json", s)
    return s


def make_program(name: str, make, ctx):
    """(program, None) or (None, (status, cause)) for a method that could not make one."""
    from psag.execute.methods import MethodError
    from psag.robot.ik import UnreachablePose
    from psag.transfer.errors import TransferError, UnreachableKey

    try:
        return make(ctx), None
    except (UnreachablePose, UnreachableKey) as exc:
        return None, ("unreachable", f"unreachable: {exc}")
    except (MethodError, TransferError) as exc:
        return None, ("no_program", f"no_program: {exc}")
    except Exception as exc:          # a method's own bug: this trial's failure, not the batch's
        log.exception("method %s failed", name)
        return None, ("error", f"error: {type(exc).__name__}: {exc}")


def run_method(name: str, make, ctx, trial, spec, cfg: ExecuteConfig, transfer: TransferConfig,
               out_dir: pathlib.Path, reports: pathlib.Path | None = None) -> tuple[dict, dict]:
    """(status, facts) of method `name` (make: MethodContext -> MethodProgram) on `trial` (spec: its
    varied scene, table frame)."""
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    mp, failed = make_program(name, make, ctx)
    facts = {"method_s": round(time.perf_counter() - t0, 2)}
    if failed:
        return _status(out_dir, name, trial.id, *failed), facts
    facts["notes"] = mp.notes
    try:
        status, more = execute_program(name, mp, ctx.params, trial, spec, cfg, transfer, out_dir, reports)
    except Exception as exc:          # the world or station could not be built from this program
        log.exception("executing %s on %s failed", name, trial.id)
        return _status(out_dir, name, trial.id, "error", f"error: {type(exc).__name__}: {exc}", mp.control), facts
    facts.update(more)
    facts["seconds"] = round(time.perf_counter() - t0, 2)
    return status, facts


def gain(mp, params, cfg: ExecuteConfig) -> float:
    """Eq. 2's gain along the contact normal: the method's k2 (or execute.k2) under hybrid control
    with a contact normal, else 0 (position control)."""
    if mp.control not in ("hybrid", "position"):
        raise ValueError(f"control must be 'hybrid' or 'position', got {mp.control!r}")
    if mp.control == "position" or mp.contact_normal is None:
        return 0.0
    return float((params or {}).get("k2", cfg.k2))


def execute_program(name, mp, params, trial, spec, cfg: ExecuteConfig, transfer: TransferConfig, out_dir, reports):
    from psag.execute import figures
    from psag.execute.observe import Observer
    from psag.execute.world import build_test_world, drake_scenario, in_cell, thickened_tools, world_json
    from psag.robot.ik import DiffIK
    from psag.robot.rollout import run_rollout
    from psag.robot.scenario import load_scenario
    from psag.transfer.program import write_program

    program = mp.program
    write_program(program, out_dir / "program")
    base = load_scenario(SCENARIOS[trial.task])
    arm, tool = tool_arm(base, transfer)
    ap = program.arms[arm]
    k2 = gain(mp, params, cfg)
    robot = dataclasses.replace(transfer.robot, k2=(k2, k2, k2), force_limit=cfg.force_limit)
    if abs(program.control_dt - robot.control_dt) > 1e-12:
        raise ValueError(f"program period {program.control_dt} s differs from robot.control_dt {robot.control_dt} s")
    spec_cell = in_cell(spec, transfer.cell.scene_origin, 0.0)
    scenario = drake_scenario(base, spec_cell, {a: p.q[0] for a, p in program.arms.items()})
    X0 = DiffIK(scenario, arm, robot).tool_pose(ap.q[0]).GetAsMatrix4()
    tw = build_test_world(spec, cfg, transfer.cell.scene_origin, transfer.seed, scenario, {tool: X0})
    scenario = thickened_tools(scenario, [tool], tw.world.dx)
    mount = transfer.tools.get(tool)
    plan = tool_plan(ap, tool, mp.contact_normal if k2 > 0 else None, mount.ik_free_axis if mount else None)
    supports = [s for s in tw.supports if s in {c.name for c in tw.static}]
    observer = Observer([tool], cfg.contact_distance_m, tw.obstacle, supports)
    # a tool the transfer mounts free to spin about an axis (the rolling pin, the pizza wheel) rolls over the material
    rollers = [tool] if tool in transfer.tools and transfer.tools[tool].spin_axis is not None else []
    coupling = tw.coupling([tool], observer, cfg.sim.device, rollers=rollers)
    duration = plan.duration + cfg.settle_s
    html = str(out_dir / "meshcat.html") if cfg.meshcat else None
    t1 = time.perf_counter()
    res = run_rollout(scenario, robot, duration, plans={tool: plan}, mpm=coupling, meshcat_html=html,
                      progress=False, keep_failure=True)
    facts = {"rollout_s": round(time.perf_counter() - t1, 2), "particles": int(sum(len(b.points) for b in coupling.carved_bodies)),
             "mpm_substeps": int(coupling.substeps), "grid_res": int(tw.res), "moved_filling": tw.moved_filling}
    status, cause = outcome(res)
    ROLLOUT.write(rollout_rows(res), out_dir / "rollout.parquet")
    obs = observables(observer.rows, res.arms[arm], mp.contact_expected, robot.control_dt)
    OBSERVABLES.write(obs, out_dir / "observables.parquet")
    write_final_state(out_dir / "final_state.npz", coupling.carved_bodies, res.extra.get("mpm_state"), tw.spacing)
    lg = res.arms[arm]
    end = {tool: (lg.tool_pos[-1], lg.tool_quat[-1])} if len(lg.t) else {tool: (X0[:3, 3], quat(X0[:3, :3]))}
    write_json(out_dir / "world.json", world_json(tw, trial.task, coupling.colliders(scenario, end), end))
    st = _status(out_dir, name, trial.id, status, cause, mp.control, k2, duration)
    if reports is not None:
        figures.trial_picture(res, arm, obs, st, pathlib.Path(reports) / f"{trial.id}_{name}.png",
                              _picture_scene(out_dir / "final_state.npz", tw, scenario, tool, lg))
    return st, facts


def _picture_scene(final_state: pathlib.Path, tw, scenario, tool: str, lg) -> dict:
    """What the trial's picture draws beside the tool's path: the material at the start and the end
    (at most 3000 particles each), the supports' tops, the tool's lowest point per rollout sample (a
    knife's edge, a wheel's or a pin's underside: exact for round shapes, a box's lowest corner else)."""
    from psag.geometry import pose_matrix
    from psag.robot.geometry import lowest_z

    z = np.load(final_state)
    step = max(1, len(z["x"]) // 3000)
    shapes = scenario.tool(tool).shapes
    low = np.array([lowest_z(shapes, pose_matrix(p, q)) for p, q in zip(lg.tool_pos, lg.tool_quat)]) if len(lg.t) else None
    return {"x0": z["x0"][::step], "x": z["x"][::step], "supports": dict(tw.supports), "tool_low": low}


def outcome(res) -> tuple[str, str]:
    """(status, cause) of a rollout: diverged (the MPM world blew up) or another failure while
    advancing, else a force-limit stop, else completed."""
    from psag.sim import SimulationDiverged

    failure = res.extra.get("failure")
    if failure is not None:
        kind = "diverged" if isinstance(failure, SimulationDiverged) else "error"
        return kind, f"{kind}: at t = {res.extra['failure_time']:.3f} s: {type(failure).__name__}: {failure}"
    stops = [r for r in res.stops.values() if r.stopped]
    if stops:
        return "force_limit", "force_limit: " + "; ".join(r.message() for r in stops)
    return "completed", ""


def observables(rows: list[dict], arm_log, contact_expected, dt: float) -> dict[str, list]:
    """Per exchange step; the support force adds the Drake contact on the tool (the sensor's reading
    less the engine's wrench) to the material's force on the supports."""
    t = np.array([r["time"] for r in rows], float)
    out = {k: [] for k in ("time", "tool_force_N", "support_force_N", "tool_contact", "contact_expected", "obstacle_min_m")}
    if not len(rows):
        return out
    drake = np.zeros(len(t))
    if arm_log.wrench_measured is not None and arm_log.wrench_engine is not None and len(arm_log.t):
        rigid = np.linalg.norm(arm_log.wrench_measured[:, :3] - arm_log.wrench_engine[:, :3], axis=1)
        drake = np.interp(t, arm_log.t, rigid)
    expected = np.asarray(contact_expected, bool)
    idx = np.clip(np.round(t / dt).astype(int) - 1, 0, len(expected) - 1)
    past = np.round(t / dt).astype(int) - 1 >= len(expected)         # the settling after the program: none planned
    out["time"] = t.tolist()
    out["tool_force_N"] = [r["tool_force_N"] for r in rows]
    out["support_force_N"] = (drake + np.array([r["support_mpm_N"] for r in rows])).tolist()
    out["tool_contact"] = [bool(r["tool_contact"]) for r in rows]
    out["contact_expected"] = (expected[idx] & ~past).tolist()
    out["obstacle_min_m"] = [r["obstacle_min_m"] for r in rows]
    return out


def write_final_state(path, bodies, state, spacing: float) -> None:
    x0 = np.concatenate([b.points for b in bodies]).astype(np.float32)
    body = np.concatenate([np.full(len(b.points), i, np.int16) for i, b in enumerate(bodies)])
    mass = np.concatenate([np.full(len(b.points), b.particle_volume * b.material.density, np.float32) for b in bodies])
    x = x0 if state is None else np.asarray(state.x, np.float32)
    if state is not None and (len(x) != len(x0) or list(state.body_names) != [b.name for b in bodies]
                              or not np.array_equal(np.asarray(state.body_id), body)):
        raise ValueError(f"final state: {len(x)} particles of {list(state.body_names)}, the world has "
                         f"{len(x0)} of {[b.name for b in bodies]}")
    write_npz(pathlib.Path(path), x0=x0, x=x, body=body, body_names=np.array([b.name for b in bodies]),
              mass=mass, spacing=np.float64(spacing))
