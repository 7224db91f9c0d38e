"""The robot program: per arm, per control step, the tool pose, the force target and the joints.

Key poses (the retargeted trajectory's samples) are solved by Drake's InverseKinematics
(psag.robot.ik.PoseIK: joint limits, the clearance between the arms, restarts, each seeded by
the previous key's solution; a tool round about an axis of its frame, the carton, is free to turn
about it: the key pose then takes the turn its IK solution found); between them the tool pose is interpolated (linear position,
slerp orientation) and tracked by Drake's differential IK (psag.robot.ik.DiffIK) at the control
period from the first key's solution; where that strays from the path (a joint run into its limit),
the joints follow the path by pose-IK continuation instead (follow_path). Checked: joint position
and velocity limits, the tracking residual of every step, the arm-arm clearance over the program.
An arm that drives no tool of the task holds its start configuration.
Written as program.parquet (one row per arm and control step, the PROGRAM contract) and
program.json (robot, frames, units, control period, arms), the form a controller would take.
"""
from __future__ import annotations

import json
import pathlib
from dataclasses import dataclass, field

import numpy as np
import pyarrow as pa
from scipy.spatial.transform import Rotation, Slerp

from psag.contracts import write_json
from psag.contracts.tables import TableContract
from psag.transfer.errors import TransferError, UnreachableKey

VEC3 = pa.list_(pa.float64(), 3)
QUAT = pa.list_(pa.float64(), 4)
JOINTS7 = pa.list_(pa.float64(), 7)


def _f(name, type_, doc=""):
    return pa.field(name, type_, nullable=False, metadata={b"doc": doc.encode()} if doc else None)


PROGRAM = TableContract(
    name="program", version=1,
    fields=(_f("arm", pa.string()), _f("step", pa.int32()), _f("time", pa.float64(), "s"),
            _f("q", JOINTS7, "rad, panda_joint1..7"), _f("qd", JOINTS7, "rad/s"),
            _f("tool_pos", VEC3, "m, world (cell) frame, commanded tool frame"),
            _f("tool_quat", QUAT, "w, x, y, z, world"),
            _f("force", VEC3, "N, force the tool exerts on the material, world (f_s of Eq. 2)")),
)


@dataclass
class ArmProgram:
    arm: str
    tool: str | None
    t: np.ndarray                 # (S,) s
    q: np.ndarray                 # (S,7)
    qd: np.ndarray                # (S,7)
    tool_pose: np.ndarray         # (S,4,4) commanded
    force: np.ndarray             # (S,3)
    key_residuals: list = field(default_factory=list)   # (mm, deg) of the pose IK at every key pose
    track_residual_mm: np.ndarray | None = None        # (S,) FK(q) vs commanded
    track_residual_deg: np.ndarray | None = None
    branch_changes: int = 0       # path samples the joints' continuation could not reach (within 1 mm / 1 deg)
    key_times: np.ndarray | None = None                # (K,) s, the key poses' times in the program


@dataclass
class Program:
    scenario: str
    control_dt: float
    arms: dict[str, ArmProgram]
    header: dict


def _interp_poses(t_key: np.ndarray, X_key: np.ndarray, t: np.ndarray) -> np.ndarray:
    out = np.tile(np.eye(4), (len(t), 1, 1))
    if len(t_key) == 1:
        out[:] = X_key[0]
        return out
    for i in range(3):
        out[:, i, 3] = np.interp(t, t_key, X_key[:, i, 3])
    out[:, :3, :3] = Slerp(t_key, Rotation.from_matrix(X_key[:, :3, :3]))(np.clip(t, t_key[0], t_key[-1])).as_matrix()
    return out


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    q = np.array([w, x, y, z])
    return -q if q[0] < 0 else q


def plan_arm(pose_ik, diff_ik, arm: str, t_key: np.ndarray, X_key: np.ndarray, f_key: np.ndarray,
             dt: float, q_start: np.ndarray, free_axis=None, retime=None) -> tuple[ArmProgram, np.ndarray]:
    """Joint trajectory of `arm` following key tool poses X_key at times t_key; returns the
    program and the station's full q at its end (the other arm as in q_start). free_axis (tool frame): the tool is
    round about it, the IK may turn it about that axis (each key pose takes the turn its solution has,
    each key seeded by the one before, so the turn mostly changes little from key to key). retime
    (t_key, X_key) -> key times: applied to the key poses as solved (a turn the IK took between two keys
    must keep to the tool's rate limit too); the program's key times are then ArmProgram.key_times.

    Between the keys the tool pose is interpolated at the control period (linear position, slerp
    orientation) and differential IK tracks it from the first key's joints. Where that strays from
    the path by more than PATH_TOL_MM / PATH_TOL_DEG (its least-norm steps ran a joint into a limit,
    where it stalls: 98 mm off on a pour at the workspace's edge), the joints follow the path by
    continuation instead (`follow_path`: pose IK every PATH_IK_EVERY steps, each from the joints
    before it, joint interpolation between, refined where it strays), restarted from other IK
    solutions of the first key pose (START_TRIES) where the continuation misses a pose; the
    candidate nearer the path is kept, its missed samples in branch_changes. A key pose no IK
    reaches is UnreachableKey."""
    from psag.robot.ik import UnreachablePose
    from pydrake.math import RigidTransform

    q_full = np.asarray(q_start, float).copy()
    X_key = np.array(X_key, float)
    keys, key_res = [], []
    for k, X in enumerate(X_key):
        try:
            sol = pose_ik.solve(arm, RigidTransform(X), q_full, free_axis=free_axis)
        except UnreachablePose as exc:
            raise UnreachableKey(f"key pose {k} of {len(X_key)} (t = {t_key[k]:.3f} s): {exc}", k, len(X_key)) from None
        if free_axis is not None:        # the turn about the free axis the solution took; the position stays the target's
            X_key[k, :3, :3] = pose_ik.tool_pose(sol.q, arm).rotation().matrix()
        if k == 0:
            q_first = sol.q
        q_full = sol.q
        keys.append(sol.q_arm)
        key_res.append((sol.position_error * 1e3, sol.angle_error_deg))
    if retime is not None:
        t_key = np.asarray(retime(np.asarray(t_key, float), X_key), float)
    t = np.arange(0.0, t_key[-1] - t_key[0] + 1e-9, dt) + t_key[0]
    X = _interp_poses(t_key, X_key, t)
    F = np.stack([np.interp(t, t_key, f_key[:, i]) for i in range(3)], 1)
    key_steps = sorted({min(len(t) - 1, int(round((tk - t[0]) / dt))) for tk in t_key})
    axis = None if free_axis is None else np.asarray(free_axis, float) / np.linalg.norm(free_axis)
    # differential IK along the path from the first key's joints (cheap; it corrects its own drift within
    # the velocity limits, but its least-norm steps may run a joint into its limit and stall there)
    q = np.zeros((len(t), 7))
    q[0] = keys[0]
    for s in range(1, len(t)):
        q[s], _, _ = diff_ik.step(q[s - 1], RigidTransform(X[s]))
    missed = 0
    mm, deg = path_residuals(diff_ik, q, X, axis)
    if mm.max() > PATH_TOL_MM or deg.max() > PATH_TOL_DEG:
        # where it strays: pose IK by continuation along the path (follow_path), from other starts too
        q2, m2 = follow_path(pose_ik, diff_ik, arm, X, q_first, key_steps, free_axis)
        if m2:
            for q0 in other_starts(pose_ik, arm, X[0], q_first, free_axis, START_TRIES):
                try:
                    q3, m3 = follow_path(pose_ik, diff_ik, arm, X, q0, key_steps, free_axis, give_up_after=m2 - 1)
                except _GaveUp:
                    continue
                q2, m2 = q3, m3
                if not m2:
                    break
        mm2, deg2 = path_residuals(diff_ik, q2, X, axis)
        if (mm2.max(), deg2.max()) < (mm.max(), deg.max()):
            q, missed = q2, m2
    res_mm, res_deg = np.zeros(len(t)), np.zeros(len(t))
    for s in range(len(t)):
        X_fk = diff_ik.tool_pose(q[s]).GetAsMatrix4()
        if axis is not None:             # the commanded turn about the free axis is the joints' own
            X[s, :3, :3] = _swing(X_fk[:3, :3] @ axis, X[s, :3, :3] @ axis) @ X_fk[:3, :3]
        res_mm[s] = np.linalg.norm(X_fk[:3, 3] - X[s, :3, 3]) * 1e3
        res_deg[s] = np.degrees(Rotation.from_matrix(X_fk[:3, :3].T @ X[s, :3, :3]).magnitude())
    qd = np.vstack([np.zeros((1, 7)), np.diff(q, axis=0) / dt])
    ap = ArmProgram(arm, None, t, q, qd, X, F, key_res, res_mm, res_deg)
    ap.branch_changes = missed
    ap.key_times = np.asarray(t_key, float)
    q_end = np.asarray(q_first, float).copy()
    q_end[pose_ik_indices(pose_ik, arm)] = q[-1]
    return ap, q_end


START_TRIES = 3           # other IK solutions of the first key pose tried where the continuation misses
PATH_IK_EVERY = 25        # control steps between the continuation's pose-IK samples (refined where needed)
PATH_TOL_MM, PATH_TOL_DEG = 0.5, 0.5     # the joint interpolation between samples stays this near the path


class _GaveUp(Exception):
    pass


def other_starts(pose_ik, arm: str, X0: np.ndarray, q_first: np.ndarray, free_axis, n: int):
    """Up to n IK solutions of the pose X0 (4x4) other than q_first's: each from a random posture of the
    arm (PoseIK's seeded generator), the other arm as in q_first; those within 0.1 rad of one found
    before are skipped."""
    from psag.robot.ik import UnreachablePose
    from pydrake.math import RigidTransform

    idx = pose_ik_indices(pose_ik, arm)
    found = [np.asarray(q_first, float)[idx]]
    for _ in range(n):
        q_seed = np.asarray(q_first, float).copy()
        q_seed[idx] = pose_ik._rng.uniform(pose_ik.lo, pose_ik.hi)
        try:
            sol = pose_ik.solve(arm, RigidTransform(X0), q_seed, free_axis=free_axis, restarts=False)
        except UnreachablePose:
            continue
        if min(np.max(np.abs(sol.q_arm - f)) for f in found) < 0.1:
            continue
        found.append(sol.q_arm)
        yield sol.q


def follow_path(pose_ik, diff_ik, arm: str, X: np.ndarray, q_first: np.ndarray, must=(), free_axis=None,
                every: int = PATH_IK_EVERY, give_up_after: int | None = None) -> tuple[np.ndarray, int]:
    """(S,7) joints of `arm` along the tool poses X (S,4,4), starting from the station's q_first (whose
    tool pose is X[0]), and how many samples the continuation missed. Pose IK (psag.robot.ik.PoseIK: limits,
    clearance) at every `every`-th step and at the steps `must`, each from the previous sample's
    joints alone (the continuation stays on their branch, the solver's cost keeps it near them);
    joints interpolated linearly between samples; a stretch whose interpolation strays from the path
    by more than PATH_TOL_MM / PATH_TOL_DEG (the free axis's turn aside) gets a sample at its middle,
    down to single steps. A sample the continuation cannot reach within the check's 1 mm / 1 deg (a
    joint limit in the way, the workspace's edge) takes its nearest try and is counted; give_up_after:
    stop (_GaveUp) past that many."""
    from psag.robot.ik import UnreachablePose
    from pydrake.math import RigidTransform

    S = len(X)
    idx = pose_ik_indices(pose_ik, arm)
    axis = None if free_axis is None else np.asarray(free_axis, float) / np.linalg.norm(free_axis)
    full = {0: np.asarray(q_first, float).copy()}
    missed = 0

    def solve(s: int, q_from: np.ndarray) -> np.ndarray:
        nonlocal missed
        try:
            return pose_ik.solve(arm, RigidTransform(X[s]), q_from, free_axis=free_axis, restarts=False).q
        except UnreachablePose as exc:
            # out of the continuation's reach (a joint limit in the way, the workspace's edge): its nearest
            # try, the miss shown in the track residual; restarts would land on another branch, a jump
            # of the joints that no controller follows within the velocity limits
            missed += 1
            if give_up_after is not None and missed > give_up_after:
                raise _GaveUp() from None
            return exc.best.q

    def misses(a: int, b: int) -> bool:
        qa, qb = full[a][idx], full[b][idx]
        for s in range(a + 1, b):
            u = (s - a) / (b - a)
            X_fk = diff_ik.tool_pose((1 - u) * qa + u * qb).GetAsMatrix4()
            if np.linalg.norm(X_fk[:3, 3] - X[s, :3, 3]) * 1e3 > PATH_TOL_MM:
                return True
            if axis is None:
                ang = np.degrees(Rotation.from_matrix(X_fk[:3, :3].T @ X[s, :3, :3]).magnitude())
            else:
                c = float(np.clip((X_fk[:3, :3] @ axis) @ (X[s, :3, :3] @ axis), -1.0, 1.0))
                ang = np.degrees(np.arccos(c))
            if ang > PATH_TOL_DEG:
                return True
        return False

    samples = sorted(set(range(0, S, max(1, int(every)))) | {S - 1} | {int(m) for m in must})
    prev = 0
    for s in samples[1:]:
        full[s] = solve(s, full[prev])
        stack = [(prev, s)]
        while stack:                       # refine the stretch until its interpolation follows the path
            a, b = stack.pop()
            if b - a > 1 and misses(a, b):
                m = (a + b) // 2
                full[m] = solve(m, full[a])
                stack += [(m, b), (a, m)]
        prev = s
    steps = np.array(sorted(full))
    Q = np.array([full[s][idx] for s in steps])
    q = np.stack([np.interp(np.arange(S), steps, Q[:, j]) for j in range(7)], 1)
    return q, missed


def path_residuals(diff_ik, q: np.ndarray, X: np.ndarray, axis=None) -> tuple[np.ndarray, np.ndarray]:
    """Per step, (mm, deg) between the tool pose of joints q and the path X: the angle is the free
    axis's direction alone where `axis` is given (the turn about it is the tool's own)."""
    mm, deg = np.zeros(len(q)), np.zeros(len(q))
    for s in range(len(q)):
        X_fk = diff_ik.tool_pose(q[s]).GetAsMatrix4()
        mm[s] = np.linalg.norm(X_fk[:3, 3] - X[s, :3, 3]) * 1e3
        if axis is None:
            deg[s] = np.degrees(Rotation.from_matrix(X_fk[:3, :3].T @ X[s, :3, :3]).magnitude())
        else:
            deg[s] = np.degrees(np.arccos(np.clip((X_fk[:3, :3] @ axis) @ (X[s, :3, :3] @ axis), -1.0, 1.0)))
    return mm, deg


def pose_ik_indices(pose_ik, arm: str) -> list[int]:
    from psag.robot.ik import _arm_position_indices
    return _arm_position_indices(pose_ik.plant, pose_ik.station.arms[arm].model)


def _swing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector a onto unit vector b."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    v, c = np.cross(a, b), float(np.clip(a @ b, -1.0, 1.0))
    n = np.linalg.norm(v)
    if n < 1e-12:
        return np.eye(3)
    return Rotation.from_rotvec(v / n * np.arctan2(n, c)).as_matrix()


def hold_arm(arm: str, q0: np.ndarray, t: np.ndarray, tool_pose: np.ndarray) -> ArmProgram:
    S = len(t)
    return ArmProgram(arm, None, t, np.tile(q0, (S, 1)), np.zeros((S, 7)), np.tile(tool_pose, (S, 1, 1)),
                      np.zeros((S, 3)), [], np.zeros(S), np.zeros(S))


def checks(p: Program, lo: np.ndarray, hi: np.ndarray, vel: np.ndarray) -> dict:
    """Joint position and velocity limits per arm (margins, rad and rad/s; negative = violated)."""
    out = {}
    for a, ap in p.arms.items():
        out[a] = {"joint_margin_rad": float(np.min(np.minimum(ap.q - lo, hi - ap.q))),
                  "velocity_margin_rad_s": float(np.min(vel - np.abs(ap.qd)))}
    return out


def write_program(p: Program, folder: pathlib.Path) -> dict[str, pathlib.Path]:
    folder = pathlib.Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rows = {k: [] for k in ("arm", "step", "time", "q", "qd", "tool_pos", "tool_quat", "force")}
    for a in sorted(p.arms):
        ap = p.arms[a]
        for s in range(len(ap.t)):
            rows["arm"].append(a)
            rows["step"].append(s)
            rows["time"].append(float(ap.t[s]))
            rows["q"].append(ap.q[s].tolist())
            rows["qd"].append(ap.qd[s].tolist())
            rows["tool_pos"].append(ap.tool_pose[s, :3, 3].tolist())
            rows["tool_quat"].append(_quat_wxyz(ap.tool_pose[s, :3, :3]).tolist())
            rows["force"].append(ap.force[s].tolist())
    paths = {"program": folder / "program.parquet", "header": folder / "program.json"}
    PROGRAM.write(rows, paths["program"])
    write_json(paths["header"], p.header)
    return paths


def read_program(folder: pathlib.Path) -> Program:
    folder = pathlib.Path(folder)
    header_path = folder / "program.json"
    if not header_path.is_file():
        raise TransferError(f"robot program {folder}: program.json missing")
    header = json.loads(header_path.read_text())
    table = PROGRAM.read(folder / "program.parquet").to_pydict()
    arms = {}
    names = np.asarray(table["arm"])
    for a in sorted(set(table["arm"])):
        sel = np.nonzero(names == a)[0]
        sel = sel[np.argsort(np.asarray(table["step"])[sel])]
        col = lambda k: np.asarray([table[k][i] for i in sel], float)
        X = np.tile(np.eye(4), (len(sel), 1, 1))
        q = col("tool_quat")
        X[:, :3, :3] = Rotation.from_quat(np.c_[q[:, 1:], q[:, :1]]).as_matrix()
        X[:, :3, 3] = col("tool_pos")
        tool = header.get("arms", {}).get(a, {}).get("tool")
        arms[a] = ArmProgram(a, tool, col("time"), col("q"), col("qd"), X, col("force"))
    return Program(header.get("scenario", ""), float(header["control_period_s"]), arms, header)
