"""SE(3) and quaternion helpers of the whole project: poses as position + unit quaternion
(w, x, y, z), to and from 4x4 matrices and scipy Rotations (scipy does the maths).

`quat` and the functions built on it return w >= 0; `quat_wxyz_from_rpy_deg` keeps scipy's sign
(the robot's scenarios were written against it).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def unit_quat(quat) -> tuple[float, float, float, float]:
    """(w, x, y, z) scaled to unit norm; a zero or non-finite quaternion is an error."""
    q = np.asarray(quat, dtype=np.float64).reshape(4)
    n = np.linalg.norm(q)
    if not np.isfinite(n) or n < 1e-9:
        raise ValueError(f"quaternion {tuple(q)} is not a rotation (zero or non-finite norm)")
    return tuple(float(v) for v in q / n)


def quat_to_matrix(quat) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z), written out (the engine's colliders use it:
    the same bits as before the move, where scipy's route could differ in the last one)."""
    w, x, y, z = quat
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def rotation(quat_wxyz) -> np.ndarray:
    w, x, y, z = np.asarray(quat_wxyz, dtype=float)
    return Rotation.from_quat([x, y, z, w]).as_matrix()


def quat(rot: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix, with w >= 0."""
    x, y, z, w = Rotation.from_matrix(np.asarray(rot, dtype=float)).as_quat()
    q = np.array([w, x, y, z])
    return -q if q[0] < 0 else q


def quat_axis_angle(axis, angle_rad: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    return quat(Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle_rad).as_matrix())


def quat_euler_deg(xyz_deg) -> np.ndarray:
    """Quaternion of extrinsic x, then y, then z rotations in degrees."""
    return quat(Rotation.from_euler("xyz", xyz_deg, degrees=True).as_matrix())


def quat_wxyz_from_rpy_deg(rpy) -> np.ndarray:
    """Quaternion (w, x, y, z) of extrinsic x, y, z rotations in degrees, scipy's sign kept."""
    x, y, z, w = Rotation.from_euler("xyz", rpy, degrees=True).as_quat()
    return np.array([w, x, y, z])


def rotation_from_wxyz(q) -> Rotation:
    q = np.asarray(q, float)
    return Rotation.from_quat([q[1], q[2], q[3], q[0]])


def wxyz_from_rotation(r: Rotation) -> np.ndarray:
    x, y, z, w = r.as_quat()
    q = np.array([w, x, y, z])
    return q if q[0] >= 0 else -q


def pose_matrix(pos, quat_wxyz) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rotation(quat_wxyz)
    T[:3, 3] = np.asarray(pos, dtype=float)
    return T


def pose_of(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return T[:3, 3].copy(), quat(T[:3, :3])


def apply(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ T[:3, :3].T + T[:3, 3]


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """World-from-camera matrix of a camera at `eye` looking at `target` (OpenCV: x right, y down, z forward)."""
    eye, target, up = (np.asarray(v, dtype=float) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("look_at: view direction is parallel to the up vector")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], axis=1)
    T[:3, 3] = eye
    return T
