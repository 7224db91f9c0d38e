"""A tool's planned trajectory from simulation: the p_t^s and f_t^s of equation 2."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from psag.geometry import rotation_from_wxyz, wxyz_from_rotation


@dataclass(frozen=True)
class ToolPlan:
    tool: str
    t: np.ndarray        # (T,) [s], increasing
    pos: np.ndarray      # (T, 3) world position of the tool frame [m]
    quat: np.ndarray     # (T, 4) world orientation (w, x, y, z)
    force: np.ndarray    # (T, 3) force exerted by the material on the tool, world [N]
    # (T, 3) the contact normal of equation 2's correction (unit; zero rows: no correction there);
    # None: the correction acts per world axis
    normal: np.ndarray | None = None
    # (T, 7) the program's joints of the tool arm at these samples (its branch): the posture the
    # controller's differential IK keeps the arm's self-motion near; None: no posture regulation
    q: np.ndarray | None = None
    # a coordinate axis of the robot tool frame the tool is round about (the carton): its turn about
    # it is not tracked; None: the full orientation is
    free_axis: tuple | None = None

    def __post_init__(self):
        T = len(self.t)
        for name, arr, shape in (("pos", self.pos, (T, 3)), ("quat", self.quat, (T, 4)), ("force", self.force, (T, 3))):
            if np.shape(arr) != shape:
                raise ValueError(f"plan of {self.tool}: {name} has shape {np.shape(arr)}, expected {shape}")
        if T < 1 or np.any(np.diff(self.t) <= 0):
            raise ValueError(f"plan of {self.tool}: times must be increasing, got {T} samples")
        if not np.all(np.isfinite(self.pos)) or not np.all(np.isfinite(self.force)):
            raise ValueError(f"plan of {self.tool}: non-finite position or force")
        if self.normal is not None:
            n = np.asarray(self.normal, float)
            if n.shape != (T, 3) or not np.all(np.isfinite(n)):
                raise ValueError(f"plan of {self.tool}: normal has shape {n.shape} (expected {(T, 3)}) or non-finite rows")
            norms = np.linalg.norm(n, axis=1)
            bad = np.where((norms > 1e-9) & (np.abs(norms - 1.0) > 1e-3))[0]
            if len(bad):
                raise ValueError(f"plan of {self.tool}: normal at sample {bad[0]} is neither unit nor zero")
            object.__setattr__(self, "normal", n)
        if self.q is not None:
            qj = np.asarray(self.q, float)
            if qj.shape != (T, 7) or not np.all(np.isfinite(qj)):
                raise ValueError(f"plan of {self.tool}: q has shape {qj.shape} (expected {(T, 7)}) or non-finite rows")
            object.__setattr__(self, "q", qj)
        bad = np.where(np.abs(np.linalg.norm(self.quat, axis=1) - 1.0) > 1e-3)[0]
        if len(bad):
            raise ValueError(f"plan of {self.tool}: quaternion at sample {bad[0]} is not unit norm (w, x, y, z)")
        if T > 1:  # built once: at() runs every control period
            rots = Rotation.from_quat(np.c_[self.quat[:, 1:], self.quat[:, :1]])
            object.__setattr__(self, "_slerp", Slerp(self.t, rots))

    @staticmethod
    def hold(tool: str, pos, quat, force=(0.0, 0.0, 0.0), duration: float = 1.0) -> "ToolPlan":
        return ToolPlan(tool, np.array([0.0, duration]), np.array([pos, pos], float),
                        np.array([quat, quat], float), np.array([force, force], float))

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pos, quat, force) at time t: linear in position and force, slerp in orientation;
        held at the ends."""
        tc = float(np.clip(t, self.t[0], self.t[-1]))
        if len(self.t) == 1:
            return self.pos[0].copy(), self.quat[0].copy(), self.force[0].copy()
        pos = np.array([np.interp(tc, self.t, self.pos[:, i]) for i in range(3)])
        f = np.array([np.interp(tc, self.t, self.force[:, i]) for i in range(3)])
        q = wxyz_from_rotation(self._slerp([tc])[0])
        return pos, q, f

    def q_at(self, t: float) -> np.ndarray | None:
        """The planned joints at time t (linear between samples, held at the ends); None without them."""
        if self.q is None:
            return None
        tc = float(np.clip(t, self.t[0], self.t[-1]))
        return np.array([np.interp(tc, self.t, self.q[:, j]) for j in range(7)])

    def normal_at(self, t: float) -> np.ndarray | None:
        """The contact normal in force at time t: the last sample's at or before t (a normal is a
        contact's, not something to blend between contacts); None for a plan without normals."""
        if self.normal is None:
            return None
        k = int(np.searchsorted(self.t, float(t), side="right")) - 1
        return self.normal[min(max(k, 0), len(self.t) - 1)].copy()
