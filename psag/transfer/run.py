"""One test scene through transfer: the cell's view, calibration, scene model, retargeting, the program.

`run_scene` writes into `out_dir`: cell/ (the cell's view and, apart, its ground truth),
scene_model.json (the fitted objects), trajectory.parquet-free program (program.parquet +
program.json), metrics.json (against the cell's ground truth); pictures into `reports_dir`.
Estimation never opens cell_gt.json: only psag.transfer.evaluate does, through CellView.
"""
from __future__ import annotations

import pathlib
import time
from dataclasses import dataclass

import numpy as np

from psag.config import to_plain
from psag.contracts import write_json
from psag.corpus.cell import CellView, render_cell, write_cell
from psag.corpus.scene import load_spec
from psag.geometry import pose_matrix, quat, quat_euler_deg
from psag.transfer.calibration import calibrate
from psag.transfer.config import SCENARIOS, TransferConfig
from psag.transfer.errors import TransferError
from psag.transfer.nunocs import CanonicalFrame, ObjectShift, carried_axes_frame, carry, contact_weight, retarget_poses
from psag.transfer.program import Program, checks, hold_arm, plan_arm, write_program
from psag.transfer.retarget import DemoTrajectory, read_demo
from psag.transfer.scene_model import SceneModel, build_scene_model, prompted_categories
from psag.transfer.touch import SupportContact, lowered_onto, support_contact

CLEARANCE_EVERY_S = 0.05       # arm-arm clearance is checked at this period over the program


def render_scene(cfg: TransferConfig, scene: str, out_dir: pathlib.Path) -> CellView:
    """The corpus side: the test scene as the cell's cameras see it."""
    spec = load_spec(f"test/{scene}", scene)
    write_cell(render_cell(spec, cfg.cell, cfg.seed), out_dir / "cell")
    return CellView(out_dir / "cell")


def scene_model_of(view: CellView, retriever, cfg: TransferConfig):
    rgbs = [view.rgb(i) for i in range(view.n_cameras)]
    depths = [view.depth(i) for i in range(view.n_cameras)]
    poses, problems = calibrate(rgbs, view.K, view.board, view.world_from_board, cfg.min_tags)
    categories = prompted_categories(view.prompt, retriever.categories)
    model = build_scene_model(depths, rgbs, view.K, {c: p.world_from_camera for c, p in poses.items()}, retriever,
                              cfg.segment, categories)
    return poses, problems, model


def com_in_object(obj) -> np.ndarray:
    """A fitted object's CoM in its own frame: its box centre (rigid); its frame's origin, the centroid
    (deformable)."""
    lo, hi = obj.box
    return np.zeros(3) if obj.deformable else (lo + hi) / 2


def anchor_frames(obj, demo: CanonicalFrame | None = None, symmetric_tol: float = 0.03) -> list[CanonicalFrame]:
    """The test object's candidate canonical frames (origin at its CoM: its box centre, a deformable's
    centroid), each stood upright on the table (CanonicalFrame.level): one per axis-sign flip about the
    CoM that maps its fitted shape onto itself (a box's, a round body's; any for a deformable's principal
    axes, whose signs are arbitrary), distinct ones only, the one closest to the demonstration anchor's
    frame first (both worlds are z-up). What perception sees cannot tell them apart."""
    from scipy.spatial import cKDTree

    from psag.graph.fit import SIGN_FLIPS

    c = com_in_object(obj)
    tree = cKDTree(obj.model)
    found = []
    for D in SIGN_FLIPS:
        if not obj.deformable and not np.array_equal(D, np.eye(3)):
            gap = float(tree.query((obj.model - c) @ D + c)[0].mean())
            if gap > symmetric_tol * float(obj.extents.max()):
                continue
        M = np.eye(4)
        M[:3, :3], M[:3, 3] = D, c
        F = CanonicalFrame(obj.T @ M, np.zeros(3), obj.extents).level()
        T = F.world_from_object
        if any(np.allclose(T, G.world_from_object, atol=1e-9) for _, _, G in found):
            continue
        angle = 0.0 if demo is None else float(np.arccos(np.clip(
            (np.trace(np.asarray(demo.world_from_object)[:3, :3].T @ T[:3, :3]) - 1) / 2, -1, 1)))
        found.append((round(angle, 9), len(found), F))
    return [F for _, _, F in sorted(found, key=lambda a: (a[0], a[1]))]


def test_frame(obj, demo: CanonicalFrame | None = None, symmetric_tol: float = 0.03) -> CanonicalFrame:
    """The test object's canonical frame: of its candidates (anchor_frames), the one closest to the
    demonstration anchor's frame."""
    return anchor_frames(obj, demo, symmetric_tol)[0]


SIZE_MATCH = 1.6     # a test object whose extents are all within this factor of the demo anchor's may stand in for it
# what an extent is known to within, besides its factor: a flat object's thickness is its top seen from above
# down to the segmentation's clearance cut over the table, in depth noise (a 1.5 cm board came out 1.9 cm
# in the cell and 4.3 cm in a ci video); size ratios are taken between extents plus this
EXTENT_SLACK_M = 0.02


def pick_anchor(model: SceneModel, label: str, extents: np.ndarray, scene: str, near: np.ndarray | None = None):
    """The test object standing in for the demonstration's anchor, (object, how it matched): of its
    category and its size (sorted extents, each plus EXTENT_SLACK_M, all within SIZE_MATCH), the one
    nearest `near` across the table (the robot tool's start, robot_tool_start: the cell presents the task's
    object where the tool arm starts over it, and retrieval among the prompt's few words names a mug or an
    apple beside it a cup too), else the closest in log size; failing that, of its size alone (retrieval
    may name a flat dough a board while a cup takes the dough's name, or a board a pizza and a bottle the
    board); failing that, of its category at any size."""
    want = np.log(np.sort(extents) + EXTENT_SLACK_M)
    size = lambda o: float(np.abs(np.log(np.sort(o.extents) + EXTENT_SLACK_M) - want).max())
    fits = lambda o: size(o) <= np.log(SIZE_MATCH)
    found = sorted(model.find(label), key=size)
    if found and fits(found[0]):
        if near is not None:
            return min((o for o in found if fits(o)), key=lambda o: across(o, near)), "category"
        return found[0], "category"
    near = sorted((size(o), k, o) for k, o in enumerate(model.objects) if fits(o))
    if near:
        return near[0][2], "size"
    if found:
        return found[0], "category, not its size"
    raise TransferError(f"no {label!r} (nor an object of its size, extents "
                        f"{np.round(extents, 3).tolist()} m) among the fitted objects "
                        f"({', '.join(o.id for o in model.objects) or 'none'})")


def robot_tool(scenario, cfg: TransferConfig) -> tuple[str, str]:
    """(arm, tool) of the scenario's arm that carries the task's PSAG tool (a tool with a mount in cfg.tools)."""
    held = [(a.name, a.holds) for a in scenario.arms if a.holds in cfg.tools]
    if len(held) != 1:
        raise TransferError(f"scenario {scenario.name!r}: expected one arm holding a tool of {sorted(cfg.tools)}, got {held}")
    return held[0]


def _angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(Ra.T @ Rb) - 1) / 2, -1, 1)))


def consistent_flips(X: np.ndarray, R_first: np.ndarray | None) -> np.ndarray:
    """The tool's poses with each frame's axis signs chosen among the fit's sign-flip candidates
    (psag.graph.fit.SIGN_FLIPS, what a box-shaped fit cannot tell apart): the first frame's nearest
    `R_first` (the robot's start), every later one nearest the frame before, so the path turns smoothly."""
    from psag.graph.fit import SIGN_FLIPS

    out = X.copy()
    prev = R_first
    for k in range(len(X)):
        if prev is not None:
            out[k, :3, :3] = min((X[k, :3, :3] @ D for D in SIGN_FLIPS), key=lambda R: _angle(R, prev))
        prev = out[k, :3, :3]
    return out


def lip_leading(X: np.ndarray, axis) -> np.ndarray:
    """The poses of a pouring tool (its category frame: origin at the lip on the +x rim, z up its axis,
    the robot's round tool free to turn about `axis`, z) with the lip on the side the pour tilts to:
    a box fit cannot tell the lip's side from the opposite one (the sign flips of consistent_flips),
    but a pour tips the axis towards the lip, the lowest rim point it pours over. Where the first pose's
    x axis points against the horizontal way the tool's axis leans at the pose tilted most from
    upright, every pose is turned by 180 deg about the axis (the flip diag(-1, -1, 1), which keeps the
    axis)."""
    e = np.asarray(axis, float) / np.linalg.norm(axis)
    if not np.allclose(np.abs(e), [0.0, 0.0, 1.0]):
        return X
    z = X[:, :3, 2]
    k = int(np.argmin(z[:, 2]))                    # tilted most from upright
    lean = z[k, :2]
    if np.linalg.norm(lean) < 1e-6 or float(X[0, :2, 0] @ lean) >= 0.0:
        return X
    return X @ np.diag([-1.0, -1.0, 1.0, 1.0])


def _swing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector a to unit vector b."""
    from scipy.spatial.transform import Rotation

    v, c = np.cross(a, b), float(np.clip(a @ b, -1, 1))
    n = np.linalg.norm(v)
    if n < 1e-12:
        return np.eye(3) if c > 0 else Rotation.from_rotvec(np.pi * _any_normal(a)).as_matrix()
    return Rotation.from_rotvec(v / n * np.arctan2(n, c)).as_matrix()


def _any_normal(a: np.ndarray) -> np.ndarray:
    v = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
    return v / np.linalg.norm(v)


def without_spin(X: np.ndarray, axis, R_first: np.ndarray | None) -> np.ndarray:
    """The poses of a tool round about its category `axis` with the turning about that axis taken out:
    each frame's orientation is the previous one swung (smallest rotation) onto the frame's axis
    direction, the first the robot's start swung likewise."""
    e = np.asarray(axis, float) / np.linalg.norm(axis)
    out = X.copy()
    prev = R_first if R_first is not None else X[0, :3, :3]
    for k in range(len(X)):
        prev = _swing(prev @ e, X[k, :3, :3] @ e) @ prev
        out[k, :3, :3] = prev
    return out


def slowed(t: np.ndarray, X: np.ndarray, speed: float, rate_deg: float) -> tuple[np.ndarray, float]:
    """Key times with every segment stretched just enough that it asks the tool for no more than
    `speed` (m/s) and `rate_deg` (deg/s): a hand's demonstration may move faster than the arm may,
    and one quick segment should not slow the whole program. Also the overall stretch (>= 1)."""
    if len(t) < 2:
        return t, 1.0
    dt = np.diff(t)
    dp = np.linalg.norm(np.diff(X[:, :3, 3], axis=0), axis=1)
    da = np.degrees([_angle(X[k, :3, :3], X[k + 1, :3, :3]) for k in range(len(X) - 1)])
    dt2 = np.maximum.reduce([dt, dp / speed, da / rate_deg])
    t2 = t[0] + np.r_[0.0, np.cumsum(dt2)]
    return t2, float((t2[-1] - t2[0]) / (t[-1] - t[0]))


TABLE_CLEARANCE_M = 0.005     # the robot's tool keeps this far above the table top (z = 0 in the cell)


def above_table(X_key: np.ndarray, shapes, clearance: float = TABLE_CLEARANCE_M) -> tuple[np.ndarray, np.ndarray]:
    """(key poses, lift per key [m]): each robot-tool pose whose tool (its shapes, psag.robot.geometry)
    would reach below the table top plus `clearance` raised just enough: no arm can drive its tool
    into the table. The robot's tool is not the demonstration's (the robot's carton is 18 cm tall, the
    video's 13 cm: its lip where the video's lip is, upright on the table, puts the robot's carton 2-3 cm
    into the table), and a perceived path may run low (the ci pizza PSAG's wheel centre 2 cm below the
    demonstration's, its rim 1.5 cm under the table top). A pose above the table is never moved."""
    from psag.robot.geometry import lowest_z

    out = np.array(X_key, float)
    lift = np.array([max(0.0, clearance - lowest_z(shapes, X)) for X in out])
    out[:, 2, 3] += lift
    return out, lift


def robot_key_poses(cfg: TransferConfig, scenario, X_tool: np.ndarray, n_frames: int,
                    tool_label: str, support: SupportContact | None = None,
                    times: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, str, np.ndarray, np.ndarray]:
    """(key frame indices, key poses of the robot's tool frame, how their orientation was made, lift per
    key [m], touch-down correction per key [m]) of the PSAG tool's poses X_tool (category frame), as
    plan_program drives them: every key_stride-th frame and the last, the tool's axis-sign flips made
    continuous from the scenario's start (a pouring tool's lip leading, a roller's spin taken out),
    through the tool's mount, its contact with the receptacle kept where `support` has one (on the
    receptacle's top at its contact frames, psag.transfer.touch; `times`: the frames' times), lifted
    above the table. A tool retrieved as another category keeps the path's positions and the start's
    orientation."""
    arm, tool = robot_tool(scenario, cfg)
    m = cfg.tools[tool]
    X_mount = pose_matrix(m.pos, quat_euler_deg(m.rpy_deg))
    keys = np.arange(0, n_frames, cfg.key_stride)
    if keys[-1] != n_frames - 1:
        keys = np.r_[keys, n_frames - 1]
    start = scenario.arm(arm).start
    R_start = pose_matrix(start.pos, start.quat)[:3, :3] if start else None
    if tool_label == tool:
        R_first = None if R_start is None else R_start @ X_mount[:3, :3].T
        X_cat = consistent_flips(X_tool[keys], R_first)
        if m.ik_free_axis is not None:
            X_cat = lip_leading(X_cat, m.ik_free_axis)
        if m.spin_axis is not None:
            X_cat = without_spin(X_cat, m.spin_axis, R_first)
        X_key, orientation = X_cat @ X_mount, "psag (axis-sign flips made continuous from the scenario's start)"
    else:
        X_key = np.tile(np.eye(4), (len(keys), 1, 1))
        X_key[:, :3, 3] = X_tool[keys, :3, 3]
        X_key[:, :3, :3] = R_start if R_start is not None else X_tool[keys[0], :3, :3] @ X_mount[:3, :3]
        orientation = f"scenario start (the PSAG's tool was retrieved as {tool_label!r}, not {tool!r})"
    touched = np.zeros(len(keys))
    if support is not None:
        if times is None:
            raise ValueError("robot_key_poses: a support contact needs the frames' times")
        X_key, touched = lowered_onto(X_key, np.asarray(times, float)[keys], scenario.tool(tool).shapes,
                                      support.contact[keys], support.top_z)
    X_key, lifted = above_table(X_key, scenario.tool(tool).shapes)
    return keys, X_key, orientation, lifted, touched


def holding(cfg: TransferConfig, scenario, arm: str, pose_ik, held_at: np.ndarray | None) -> tuple[np.ndarray, dict]:
    """(the station's q with every arm but `arm` that carries a holder (cfg.holders) holding the perceived
    object at `held_at` (its CoM), the others at their start configuration; {holder arm: its joints})."""
    from psag.robot.ik import UnreachablePose
    from pydrake.math import RigidTransform

    q_start, held = pose_ik.station.default_q().copy(), {}
    for a in scenario.arms:             # a holder holds the perceived object where it is
        if a.name != arm and a.holds in cfg.holders and held_at is not None and a.start is not None:
            X_h = pose_matrix(a.start.pos, a.start.quat)
            X_h[:3, 3] = np.asarray(held_at, float) - X_h[:3, :3] @ np.asarray(cfg.holders[a.holds], float)
            try:
                sol = pose_ik.solve(a.name, RigidTransform(X_h), q_start)
            except UnreachablePose as exc:
                raise TransferError(f"holding the object with the {a.holds}: {exc}") from None
            q_start, held[a.name] = sol.q, sol.q_arm
    return q_start, held


def keys_reached(cfg: TransferConfig, task: str, X_tool: np.ndarray, tool_label: str,
                 held_at: np.ndarray | None = None, pose_ik=None) -> tuple[int, float]:
    """How far the task's robot gets along the PSAG tool's poses X_tool (category frame): (the key poses
    of plan_program reached by pose IK in a row from the first, each seeded by the one before, as
    plan_arm solves them; the residual score of the first one missed, mm + deg, 0 where none is).
    The other arms hold as in plan_program. `pose_ik`: a psag.robot.ik.PoseIK of the task's scenario to
    reuse."""
    from psag.robot.ik import PoseIK, UnreachablePose
    from psag.robot.scenario import load_scenario
    from pydrake.math import RigidTransform

    pose_ik = pose_ik if pose_ik is not None else PoseIK(load_scenario(SCENARIOS[task]), cfg.robot)
    scenario = pose_ik.station.scenario
    arm, tool = robot_tool(scenario, cfg)
    free_axis = cfg.tools[tool].ik_free_axis
    _, X_key, _, _, _ = robot_key_poses(cfg, scenario, np.asarray(X_tool, float), len(X_tool), tool_label)
    try:
        q, _ = holding(cfg, scenario, arm, pose_ik, held_at)
    except TransferError:
        return 0, float("inf")
    for k, X in enumerate(X_key):
        try:
            q = pose_ik.solve(arm, RigidTransform(X), q, free_axis=free_axis).q
        except UnreachablePose as exc:
            b = exc.best
            return k, float(b.position_error * 1e3 + b.angle_error_deg) if b is not None else float("inf")
    return len(X_key), 0.0


@dataclass
class PlannedProgram:
    program: Program
    facts: dict
    key_frames: np.ndarray        # (K,) indices into the trajectory given: the key poses
    key_times: np.ndarray         # (K,) s, their times in the program (after slowing)
    arm: str                      # the arm that drives the task's tool


def build_program(cfg: TransferConfig, task: str, X_tool: np.ndarray, times: np.ndarray, force: np.ndarray,
                  has_force: bool, tool_label: str, held_at: np.ndarray | None = None,
                  support: SupportContact | None = None) -> tuple[Program, dict]:
    """(program, facts) of plan_program."""
    pp = plan_program(cfg, task, X_tool, times, force, has_force, tool_label, held_at, support)
    return pp.program, pp.facts


def plan_program(cfg: TransferConfig, task: str, X_tool: np.ndarray, times: np.ndarray, force: np.ndarray,
                 has_force: bool, tool_label: str, held_at: np.ndarray | None = None,
                 support: SupportContact | None = None) -> PlannedProgram:
    """The program of the task's station following the tool poses X_tool (category frame of the PSAG's
    tool). Where the PSAG retrieved the tool as another category (its node frame then is not the
    tool's category frame), only the path's positions are kept and the tool holds the scenario's
    start orientation; the facts say which. The other arm holds its start configuration, or, where it
    carries a holder (cfg.holders), holds the perceived object at `held_at` (its CoM). `support`: the
    PSAG's tool-receptacle contact of a cut, kept (psag.transfer.touch)."""
    from psag.robot import panda
    from psag.robot.ik import DiffIK, PoseIK
    from psag.robot.scenario import load_scenario

    scenario = load_scenario(SCENARIOS[task])
    arm, tool = robot_tool(scenario, cfg)
    m = cfg.tools[tool]
    keys, X_key, orientation, lifted, touched = robot_key_poses(cfg, scenario, X_tool, len(times), tool_label,
                                                                support, times)
    t_key, stretch = slowed(times[keys], X_key, cfg.max_tool_speed_m_s, cfg.max_tool_rate_deg_s)
    pose_ik = PoseIK(scenario, cfg.robot)
    diff_ik = DiffIK(scenario, arm, cfg.robot)
    q_default = pose_ik.station.default_q()
    q_start, held = holding(cfg, scenario, arm, pose_ik, held_at)
    # a turn about a free axis that the IK took is slowed like the rest (the key times from the solved poses)
    retime = None if m.ik_free_axis is None else (
        lambda t, X: slowed(times[keys], X, cfg.max_tool_speed_m_s, cfg.max_tool_rate_deg_s)[0])
    ap, _ = plan_arm(pose_ik, diff_ik, arm, t_key, X_key, force[keys], cfg.robot.control_dt, q_start,
                     free_axis=m.ik_free_axis, retime=retime)
    if retime is not None:
        t_key = ap.key_times
        stretch = float((t_key[-1] - t_key[0]) / (times[keys][-1] - times[keys][0])) if len(keys) > 1 else 1.0
    ap.tool = tool
    arms = {arm: ap}
    for a in scenario.arms:
        if a.name != arm:
            X_hold = pose_ik.tool_pose(q_start, a.name).GetAsMatrix4() if a.holds else np.eye(4)
            arms[a.name] = hold_arm(a.name, held.get(a.name, np.asarray(a.q0)), ap.t, X_hold)
            arms[a.name].tool = a.holds
    # arm-arm clearance over the program, with both arms where they are at each checked step
    every = max(1, int(round(CLEARANCE_EVERY_S / cfg.robot.control_dt)))
    clear = []
    for s in list(range(0, len(ap.t), every)) + [len(ap.t) - 1]:
        q = q_default.copy()
        for a in scenario.arms:
            pose_ik.plant.SetPositionsInArray(pose_ik.station.arms[a.name].model, arms[a.name].q[s], q)
        clear.append(pose_ik.min_distance(q))
    lo, hi, vel, _ = panda.joint_limits()
    header = {"robot": "two Franka Panda arms (pybullet_data URDF), tools on the flange through a force/torque sensor",
              "scenario": scenario.name, "task": task, "control_period_s": cfg.robot.control_dt,
              "time_stretch": round(stretch, 4),
              "frames": {"world": "the cell frame = the robot station's world (z up, table top at z = 0)",
                         "tool": "each arm's tool frame as in its scenario (psag/robot/scenarios)",
                         "quaternion": "w, x, y, z"},
              "units": {"time": "s", "q": "rad", "qd": "rad/s", "tool_pos": "m", "force": "N"},
              "joints": list(panda.JOINTS),
              "arms": {a.name: {"tool": a.holds, "drives_psag_tool": a.name == arm,
                                "base": {"pos": list(a.base.pos), "quat": list(a.base.quat)}} for a in scenario.arms},
              "force_source": "psag edges" if has_force else "none: the PSAG carries no forces (targets are zero)"}
    p = Program(scenario.name, cfg.robot.control_dt, arms, header)
    limits = checks(p, lo, hi, vel)
    facts = {"arm": arm, "tool": tool, "holding": sorted(held), "time_stretch": round(stretch, 3), "tool_orientation": orientation,
             "key_poses_lifted_above_table": int(np.count_nonzero(lifted > 0)), "most_lifted_mm": round(float(lifted.max()) * 1e3, 2),
             "support_contact": None if support is None else {
                 "receptacle": support.receptacle, "top_z_m": round(support.top_z, 4),
                 "contact_keys": int(np.count_nonzero(support.contact[keys])),
                 "most_lowered_mm": round(float(max(0.0, -touched.min())) * 1e3, 2),
                 "most_raised_mm": round(float(max(0.0, touched.max())) * 1e3, 2)},
             "ik_free_axis": None if m.ik_free_axis is None else list(m.ik_free_axis), "key_poses": int(len(keys)), "steps": int(len(ap.t)),
             "ik_success_rate": 1.0,
             "worst_key_residual_mm": round(max(r[0] for r in ap.key_residuals), 4),
             "worst_key_residual_deg": round(max(r[1] for r in ap.key_residuals), 4),
             "path_samples_out_of_reach": int(ap.branch_changes),
             "worst_track_residual_mm": round(float(ap.track_residual_mm.max()), 4),
             "worst_track_residual_deg": round(float(ap.track_residual_deg.max()), 4),
             "min_arm_clearance_m": round(float(min(clear)), 4), "limits": limits,
             "within_limits": all(v["joint_margin_rad"] >= -1e-6 and v["velocity_margin_rad_s"] >= -1e-6
                                  for v in limits.values())}
    return PlannedProgram(p, facts, keys, t_key, arm)


def model_json(model: SceneModel) -> dict:
    return {"table_plane": model.table_plane.round(6).tolist(),
            "categories": None if model.categories is None else list(model.categories),
            "objects": [{"id": o.id, "category": o.category, "deformable": o.deformable,
                         "similarity": round(o.similarity, 4), "points": int(len(o.points)),
                         "pos": o.T[:3, 3].round(5).tolist(), "quat": quat(o.T[:3, :3]).round(6).tolist(),
                         "box_lo": o.box[0].round(5).tolist(), "box_hi": o.box[1].round(5).tolist(),
                         "icp_residual_m": None if o.deformable else round(o.residual, 6)} for o in model.objects]}


def run_scene(cfg: TransferConfig, scene: str, psag_dir: pathlib.Path, shapes_dir: pathlib.Path,
              out_dir: pathlib.Path, reports_dir: pathlib.Path, evaluate: bool = True) -> tuple[dict, dict]:
    """(metrics, facts) of one test scene. A scene whose object is not found or whose program has a pose
    out of reach is recorded as failed in its metrics (`error`, no program files); what breaks the
    cell itself (no camera calibrated, no table) raises."""
    from psag.graph.retrieval import Retriever
    from psag.transfer import evaluate as E
    from psag.transfer import figures

    facts, t0 = {}, time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    view = render_scene(cfg, scene, out_dir)
    facts["render_s"] = round(time.perf_counter() - t0, 2)
    retriever = Retriever.load(shapes_dir)
    t1 = time.perf_counter()
    poses, problems, model = scene_model_of(view, retriever, cfg)
    facts["perceive_s"] = round(time.perf_counter() - t1, 2)
    write_json(out_dir / "scene_model.json", model_json(model))
    metrics: dict = {"scene": scene, "task": view.task, "cameras_calibrated": len(poses), "calibration_problems": problems,
                     "psag_source": cfg.psag_source, "reoptimised": False,
                     "reoptimisation": "off (transfer.reoptimise: false)" if not cfg.reoptimise else "not reached"}
    if evaluate and view.has_ground_truth:
        spec = load_spec(f"test/{scene}", scene)
        truth = view.ground_truth()
        metrics["calibration"] = E.calibration_errors(poses, truth)
        metrics["objects"] = E.object_errors(model, spec, cfg.seed, truth, cfg.match_m, cfg.round_tol)
    try:
        program = _transfer(cfg, scene, view, poses, model, retriever, psag_dir, shapes_dir, out_dir, reports_dir,
                            metrics, facts)
    except TransferError as exc:
        # the scene's own failure (its object not found, a pose out of reach): recorded, the others go on
        from psag.transfer.errors import UnreachableKey
        metrics["error"] = f"scene {scene!r}: {exc}"
        metrics["program"] = {"error": str(exc), "ik_success_rate":
                              round(exc.solved / exc.total, 4) if isinstance(exc, UnreachableKey) else 0.0}
        program = None
    write_json(out_dir / "metrics.json", metrics)
    if program is None:
        figures.scene_picture(view, poses, model, None, None, reports_dir / f"{scene}_scene.png")
    return metrics, facts


@dataclass
class Retargeted:
    """The demonstration's tool trajectory carried onto the test scene's anchor object."""
    demo: DemoTrajectory
    anchor: object                # psag.transfer.scene_model.FittedObject: the test object it anchors on
    matched: str                  # how the anchor matched ("category" | "size")
    frame: CanonicalFrame         # the test anchor's canonical frame
    X_tool: np.ndarray            # (T,4,4) the tool's category-frame poses, cell frame
    on_object: "OnObject | None" = None   # the contact region carried onto the test object (None: no object)


@dataclass
class OnObject:
    """The tool's path moved onto the test object standing in for the demonstration's object (the node the
    tool acts on, besides the anchor): per tool frame the horizontal shift added to the anchor-mapped path
    (the weight times the shift of the contact region), and the shift of the object itself."""
    test_object: object           # FittedObject
    frame: CanonicalFrame         # its canonical frame (carried_axes_frame)
    shift: ObjectShift
    weight: np.ndarray            # (T,) contact_weight of the tool frames
    tool_shift: np.ndarray        # (T,3) cell, m
    object_shift: np.ndarray      # (3,) cell, m: the demonstration object's centre, anchor-mapped, to the test object's


def object_centre(obj) -> np.ndarray:
    """A fitted object's centre (cell): com_in_object carried by its pose."""
    return obj.T[:3, :3] @ com_in_object(obj) + obj.T[:3, 3]


def across(obj, point: np.ndarray) -> float:
    """A fitted object's centre's distance from `point` across the table (horizontally) [m]."""
    return float(np.linalg.norm((object_centre(obj) - np.asarray(point, float))[:2]))


def object_points(obj) -> np.ndarray:
    """A fitted object's shape (its fitted model, a deformable's points) in the cell."""
    return np.asarray(obj.model, float) @ obj.T[:3, :3].T + obj.T[:3, 3]


def pick_object(model: SceneModel, label: str | None, exclude: set[str], anchor_frame: CanonicalFrame,
                near: np.ndarray):
    """The test object standing in for the demonstration's object (the one the tool acts on, resting on the
    anchor): of the fitted objects but the anchor (`exclude`), those whose centre lies over the test anchor
    (inside its box across the vertical); of its category the one nearest `near` (the demonstration object's
    centre, anchor-mapped), else the nearest; None where none lies over the anchor."""
    over = []
    for o in model.objects:
        if o.id in exclude:
            continue
        n = anchor_frame.to_nunocs(object_centre(o)[None])[0]
        if np.all(np.abs(n[:2]) <= 0.5):
            over.append(o)
    if not over:
        return None
    same = [o for o in over if o.category == label]
    return min(same or over, key=lambda o: across(o, near))


def on_object(demo: DemoTrajectory, model: SceneModel, anchor, F: CanonicalFrame) -> OnObject | None:
    """Where the PSAG has the tool in contact with an object besides the anchor (demo.object), the shift that
    carries the contact region (the centroid of the contact edges' regions, the tool's origin where none is
    recorded) from where the anchor's map puts it to the same NUNOCS point of the test object standing in for
    it (pick_object), horizontally; the tool's path takes it fully from its first to its last contact frame
    and eases in over the approach and out over the retreat (contact_weight), so it stays continuous and
    starts and ends where the anchor's map has it."""
    if demo.object is None or demo.object_frame is None or demo.object_contact is None or not demo.object_contact.any():
        return None
    near = carry(demo.anchor_frame, F, demo.object_frame.world_from_object[:3, 3][None])[0]
    obj = pick_object(model, demo.object_label, {anchor.id}, F, near)
    if obj is None:
        return None
    frame = carried_axes_frame(demo.object_frame, demo.anchor_frame, F, object_centre(obj), object_points(obj))
    shift = ObjectShift(demo.anchor_frame, F, demo.object_frame, frame)
    c = demo.object_contact
    where = np.where(np.isfinite(demo.object_contact_points), demo.object_contact_points, demo.tool_world[:, :3, 3]) \
        if demo.object_contact_points is not None else demo.tool_world[:, :3, 3]
    d = shift(where)
    idx = np.flatnonzero(c)
    nearest = idx[np.argmin(np.abs(np.arange(len(c))[:, None] - idx[None]), axis=1)]
    w = contact_weight(demo.times, c)
    tool_shift = w[:, None] * d[nearest]
    return OnObject(obj, frame, shift, w, tool_shift, shift(demo.object_frame.world_from_object[:3, 3][None])[0])


def node_shift(rt: "Retargeted"):
    """The transferred PSAG's share of the contact-region correction (psag.transfer.transferred.NodeShift:
    the object the tool acts on and its pieces, and the tool), None where the path has none."""
    from psag.transfer.transferred import NodeShift
    if rt.on_object is None or rt.demo.tool_frames is None:
        return None
    return NodeShift(rt.on_object, rt.demo.tool, rt.demo.object_family, rt.demo.tool_frames)


def write_retargeted_psag(rt: "Retargeted", psag_dir: pathlib.Path, folder: pathlib.Path, model,
                         match_m: float) -> tuple[dict[str, pathlib.Path], dict]:
    """The demonstration's PSAG (psag_dir) carried into the cell as `rt` retargeted it, in `folder`
    (psag.transfer.transferred.write_transferred: its files, what was matched)."""
    from psag.transfer.transferred import AnchorMap, write_transferred
    return write_transferred(folder, pathlib.Path(psag_dir), rt.demo.anchor, rt.demo.tool, rt.anchor.T,
                             AnchorMap(rt.demo.anchor_frame, rt.frame), model, match_m, node_shift(rt))


def on_object_facts(rt: "Retargeted") -> dict | None:
    """What the contact-region correction did, for the metrics (None: no object besides the anchor)."""
    on = rt.on_object
    if on is None:
        return None
    return {"demo_object": rt.demo.object, "test_object": on.test_object.id,
            "contact_frames": int(np.count_nonzero(rt.demo.object_contact)),
            "object_shift_mm": np.round(on.object_shift * 1e3, 2).tolist(),
            "most_tool_shift_mm": round(float(np.linalg.norm(on.tool_shift, axis=1).max()) * 1e3, 2)}


def mapped_on_object(demo: DemoTrajectory, model: SceneModel, anchor, F: CanonicalFrame):
    """((T,4,4) the tool's poses mapped through the anchor frame F, moved onto the test object; OnObject)."""
    X = retarget_poses(demo.tool_world, [demo.anchor_frame] * len(demo.times), F)
    on = on_object(demo, model, anchor, F)
    if on is not None:
        X[:, :3, 3] += on.tool_shift
    return X, on


def demo_video(cfg: TransferConfig, task: str) -> str:
    video = cfg.videos.get(task)
    if video is None:
        raise TransferError(f"no demonstration video for task {task!r} in transfer.videos")
    return video


def retarget_demo(video: str, psag_dir: pathlib.Path, model: SceneModel, library_points, scene: str,
                  start: np.ndarray | None = None, library_categories=None, reach=None) -> Retargeted:
    """Read the demonstration's PSAG, pick the test anchor, NUNOCS-retarget the tool's poses onto it.
    The anchor's frame is one of its candidates (anchor_frames: the axis-sign flips its fitted shape, or a
    deformable's principal axes, cannot tell apart), the one closest to the demonstration anchor's frame,
    unless the robot cannot follow the path it gives: `reach` ((T,4,4) tool poses, cell; the tool's
    label; the object's CoM, where a holder holds it -> (key poses reached in a row from the first,
    residual score of the first missed), robot_reach) then takes, of
    the candidates, the one whose path the robot gets furthest along (ties: the closest to the
    demonstration's). The two worlds share only their up axis, so that closeness says nothing of the
    anchor's heading; the robot that is to follow the path does. A rigid anchor of a category round about
    its up axis (round_category: a cup) has no heading of its own, in the video nor in the cell (its
    fitted frame's heading is the fit's noise): its frame is then turned about the vertical through its
    CoM to the heading that starts the tool nearest `start` (the tool's cell position at the robot's
    start, robot_tool_start), where one is given."""
    demo = read_demo(video, psag_dir, library_points)
    anchor, matched = pick_anchor(model, demo.anchor_label, demo.anchor_frame.extents, scene, start)
    frames = anchor_frames(anchor, demo.anchor_frame)
    mapped = lambda F: mapped_on_object(demo, model, anchor, F)[0]
    round_ = (start is not None and not anchor.deformable
              and round_category(anchor.category, library_points, library_categories))
    frame = frames[0] if reach is None or round_ else reached_frame(frames, mapped, reach, demo.tool_label)
    if round_:
        frame = heading_nearest(demo.anchor_frame, frame, demo.tool_world[0, :3, 3], start)
    X, on = mapped_on_object(demo, model, anchor, frame)
    return Retargeted(demo, anchor, matched, frame, X, on)


def reached_frame(frames: list[CanonicalFrame], mapped, reach, tool_label: str) -> CanonicalFrame:
    """Of the anchor's candidate frames (closest to the demonstration's first), the one whose mapped
    tool path (`mapped`: frame -> (T,4,4)) the robot gets furthest along (`reach`, robot_reach: key poses
    reached in a row from the first, then the least residual of the first one missed); the first
    whose path is reached whole (those after it are not tried), the first where none gets further."""
    if len(frames) == 1:
        return frames[0]
    best = None
    for F in frames:
        got, miss = reach(mapped(F), tool_label, F.world_from_object[:3, 3])
        if miss == 0.0:
            return F                       # reached whole
        if best is None or (-got, miss) < best[0]:
            best = ((-got, miss), F)
    return best[1]


def robot_reach(cfg: TransferConfig, task: str):
    """The `reach` of retarget_demo for the task's robot: (X_tool (T,4,4) PSAG tool poses, category frame,
    cell; tool_label; held_at) -> keys_reached, one PoseIK of the task's scenario for every call."""
    from psag.robot.ik import PoseIK
    from psag.robot.scenario import load_scenario

    pose_ik = PoseIK(load_scenario(SCENARIOS[task]), cfg.robot)
    return lambda X, tool_label, held_at: keys_reached(cfg, task, X, tool_label, held_at, pose_ik)


ROUND_MIN = 0.97         # outline radius, least over greatest of 8 headings, of a shape round about its up axis
HEADING_STEP_DEG = 5     # headings tried for a round anchor


def round_category(category: str, library_points, library_categories) -> bool:
    """Whether every shape of `category` in the shape library is round about its up axis (round_about_up);
    False without a library. The category, not the fitted shape: the fit scales its library shape along
    the shape's principal axes and may lie it on its side, so a fitted cup need not be round about any
    axis of its frame, while the object stands upright on the table (CanonicalFrame.level)."""
    if library_points is None or library_categories is None:
        return False
    shapes = [p for p, c in zip(library_points, library_categories) if c == category]
    return bool(shapes) and all(round_about_up(p) for p in shapes)


def round_about_up(model: np.ndarray, sectors: int = 8) -> bool:
    """Whether a shape (points in its category frame) is round about the category's up axis (z,
    psag.graph.fit.CATEGORY_UP: the axis that stands vertical when the object rests): its outline across
    z reaches as far out (the 95th percentile of the radius, each axis normalised by its extent) in each
    of `sectors` headings to within ROUND_MIN. A box's outline reaches sqrt(2) further at its corners
    (ratio 0.71), a board's or a carton's ~0.75; a cup's, a bottle's 0.98-1.0 (the ci shape library)."""
    P = np.asarray(model, float)
    lo, hi = P.min(0)[:2], P.max(0)[:2]
    U = (P[:, :2] - (lo + hi) / 2) / np.maximum((hi - lo) / 2, 1e-9)
    ang, rad = np.arctan2(U[:, 1], U[:, 0]), np.hypot(U[:, 0], U[:, 1])
    k = np.floor((ang + np.pi / sectors) / (2 * np.pi / sectors)).astype(int) % sectors
    reach = [np.percentile(rad[k == i], 95) if np.count_nonzero(k == i) >= 3 else 0.0 for i in range(sectors)]
    return max(reach) > 0 and min(reach) / max(reach) >= ROUND_MIN


def heading_nearest(demo: CanonicalFrame, test: CanonicalFrame, p_demo: np.ndarray, start: np.ndarray) -> CanonicalFrame:
    """The test frame turned about the vertical through its CoM (in HEADING_STEP_DEG steps) so that the
    demonstration point p_demo (demo world), carried onto it, lands nearest `start` (cell)."""
    p0 = np.asarray(p_demo, float)[None]
    return min((turned_about_up(test, d) for d in range(0, 360, HEADING_STEP_DEG)),
               key=lambda F: float(np.linalg.norm(carry(demo, F, p0)[0] - np.asarray(start, float))))


def turned_about_up(frame: CanonicalFrame, deg: float) -> CanonicalFrame:
    """The canonical frame turned by `deg` about the world vertical through its CoM (extents kept)."""
    from scipy.spatial.transform import Rotation

    T = np.asarray(frame.world_from_object, float)
    Rz = Rotation.from_euler("z", deg, degrees=True).as_matrix()
    com_w = T[:3, :3] @ np.asarray(frame.com, float) + T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = Rz @ T[:3, :3]
    out[:3, 3] = com_w - out[:3, :3] @ np.asarray(frame.com, float)
    return CanonicalFrame(out, np.asarray(frame.com, float), np.asarray(frame.extents, float))


def robot_tool_start(cfg: TransferConfig, task: str) -> np.ndarray | None:
    """Where (cell frame) the PSAG tool's category frame is when the robot's tool arm is at its
    scenario's start pose (None: the scenario gives the arm no start)."""
    from psag.robot.scenario import load_scenario

    scenario = load_scenario(SCENARIOS[task])
    arm, tool = robot_tool(scenario, cfg)
    start = scenario.arm(arm).start
    if start is None:
        return None
    m = cfg.tools[tool]
    X = pose_matrix(start.pos, start.quat) @ np.linalg.inv(pose_matrix(m.pos, quat_euler_deg(m.rpy_deg)))
    return X[:3, 3]


@dataclass
class Reoptimised:
    """Eq. 1 again in the cell: what it gave (`info`, as the metrics record it) and, when it ran and its
    tool track fits the demonstration's, the grounded tool poses and forces."""
    ran: bool
    info: dict
    seconds: float | None = None
    X_tool: np.ndarray | None = None
    force: np.ndarray | None = None
    has_force: bool = False


def reoptimise_in_cell(ground_cfg, transferred: pathlib.Path, shapes_dir: pathlib.Path, scene: str,
                       out_dir: pathlib.Path, library_points, demo: DemoTrajectory) -> Reoptimised:
    """psag.ground's Eq. 1 on the transferred PSAG (folder `transferred`), grounded into `out_dir`."""
    from psag.ground.errors import GroundError
    from psag.transfer.reoptimise import reoptimise
    try:
        r = reoptimise(transferred, shapes_dir, ground_cfg, scene, out_dir)
    except GroundError as exc:   # nothing the twin can ground: the program follows the mapped trajectory
        return Reoptimised(False, {"error": str(exc), "program_from": "mapped trajectory"})
    seconds = r.pop("seconds")
    grounded = read_demo(scene, out_dir, library_points)
    used = grounded.tool == demo.tool and len(grounded.times) == len(demo.times)
    r["program_from"] = "grounded trajectory" if used else "mapped trajectory (tool track differs)"
    if not used:
        return Reoptimised(True, r, seconds)
    return Reoptimised(True, r, seconds, grounded.tool_world, grounded.force, grounded.has_force)


def _transfer(cfg, scene, view, poses, model, retriever, psag_dir, shapes_dir, out_dir, reports_dir, metrics, facts):
    """Retargeting, the transferred PSAG and the program of one scene (metrics filled in place)."""
    from psag.transfer import figures
    video = demo_video(cfg, view.task)
    rt = retarget_demo(video, psag_dir, model, retriever.points, scene, robot_tool_start(cfg, view.task),
                       retriever.categories, robot_reach(cfg, view.task))
    demo, anchor, frame, X_tool = rt.demo, rt.anchor, rt.frame, rt.X_tool
    metrics["retarget"] = {"video": video, "tool": demo.tool, "tool_label": demo.tool_label, "anchor": demo.anchor,
                           "anchor_label": demo.anchor_label, "anchor_role": demo.anchor_role, "test_anchor": anchor.id,
                           "anchor_matched_by": rt.matched, "frames": int(len(demo.times))}
    _, carried = write_retargeted_psag(rt, psag_dir, out_dir / "psag", model, cfg.match_m)
    metrics["retarget"]["transferred_psag"] = carried
    metrics["retarget"]["on_object"] = on_object_facts(rt)
    times, force, has_force = demo.times, demo.force, demo.has_force
    if cfg.reoptimise:           # Eq. 1 again, in the cell at the test objects' size, from the mapped trajectory
        r = reoptimise_in_cell(cfg.ground, out_dir / "psag", shapes_dir, scene, out_dir / "psag_grounded",
                               retriever.points, demo)
        if not r.ran:
            metrics.update(reoptimised=False, reoptimisation=r.info)
        else:
            facts["reoptimise_s"] = r.seconds
            if r.X_tool is not None:
                X_tool, force, has_force = r.X_tool, r.force, r.has_force
            metrics.update(reoptimised=True, reoptimisation=r.info)
    figures.scene_picture(view, poses, model, X_tool, anchor, reports_dir / f"{scene}_scene.png")
    t2 = time.perf_counter()
    program, pf = build_program(cfg, view.task, X_tool, times - times[0], force, has_force,
                                demo.tool_label, held_at=frame.world_from_object[:3, 3],
                                support=support_contact(rt))
    facts["program_s"] = round(time.perf_counter() - t2, 2)
    write_program(program, out_dir)
    metrics["program"] = pf
    figures.tool_path_picture(view, poses, program, X_tool, reports_dir / f"{scene}_path.png")
    return program


def params_of(cfg: TransferConfig, scene: str) -> dict:
    p = to_plain(cfg)
    p.pop("scenes")
    p["scene"] = scene
    return p
