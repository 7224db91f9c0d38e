"""The robot program: per arm, per control step, the tool pose, the force target and the joints.

Key poses (the retargeted trajectory's samples) are solved by Drake's InverseKinematics
(psag.robot.ik.PoseIK: joint limits, the clearance between the arms, restarts, each seeded by
the previous key's solution; a tool round about an axis of its frame, the carton, is free to turn
about it: the key pose then takes the turn its IK solution found); between them the tool pose is interpolated (linear position,
slerp orientation) and tracked by Drake's differential IK (psag.robot.ik.DiffIK) at the control
period from the first key's solution. Checked: joint position and velocity limits,
the tracking residual of every step, the arm-arm clearance over the program. An arm that drives
no tool of the task holds its start configuration.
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

SNAP_RAD = 0.2            # a key pose's IK solution farther than this (any joint) from the tracked one: another branch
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
    branch_changes: int = 0       # key poses whose IK solution lies on another branch than the tracked joints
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
    program and the station's full q of the first key solution. free_axis (tool frame): the tool is
    round about it, the IK may turn it about that axis (each key pose takes the turn its solution has,
    each key seeded by the one before, so the turn mostly changes little from key to key). retime
    (t_key, X_key) -> key times: applied to the key poses as solved (a turn the IK took between two keys
    must keep to the tool's rate limit too); the program's key times are then ArmProgram.key_times."""
    from psag.robot.ik import UnreachablePose, pose_error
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
        q_full = sol.q
        keys.append(sol.q_arm)
        key_res.append((sol.position_error * 1e3, sol.angle_error_deg))
    if retime is not None:
        t_key = np.asarray(retime(np.asarray(t_key, float), X_key), float)
    t = np.arange(0.0, t_key[-1] - t_key[0] + 1e-9, dt) + t_key[0]
    X = _interp_poses(t_key, X_key, t)
    F = np.stack([np.interp(t, t_key, f_key[:, i]) for i in range(3)], 1)
    q = np.zeros((len(t), 7))
    q[0] = keys[0]
    res_mm, res_deg = np.zeros(len(t)), np.zeros(len(t))
    # differential IK tracks the interpolated path from the first key's solution (it corrects its own
    # drift within the velocity limits); a key pose whose IK solution lies far from the tracked joints
    # (another branch of the arm) is counted, not jumped to: a jump would break the velocity limits
    at_key = {int(round((tk - t[0]) / dt)): k for k, tk in enumerate(t_key)}
    jumps = 0
    for s in range(1, len(t)):
        q[s], _, _ = diff_ik.step(q[s - 1], RigidTransform(X[s]))
        if s in at_key and np.max(np.abs(keys[at_key[s]] - q[s])) > SNAP_RAD:
            jumps += 1
    for s in range(len(t)):
        dp, da = pose_error(diff_ik.tool_pose(q[s]), RigidTransform(X[s]))
        res_mm[s], res_deg[s] = dp * 1e3, da
    qd = np.vstack([np.zeros((1, 7)), np.diff(q, axis=0) / dt])
    ap = ArmProgram(arm, None, t, q, qd, X, F, key_res, res_mm, res_deg)
    ap.branch_changes = jumps
    ap.key_times = np.asarray(t_key, float)
    return ap, q_full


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
