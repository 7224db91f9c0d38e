"""A slightly moving hand-held pinhole camera (OpenCV convention: x right, y down, z forward)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from psag.geometry import look_at


@dataclass(frozen=True)
class Camera:
    K: np.ndarray            # 3x3 intrinsics, pixel centres at integer + 0.5
    width: int
    height: int
    world_from_camera: np.ndarray  # 4x4

    @property
    def camera_from_world(self) -> np.ndarray:
        return np.linalg.inv(self.world_from_camera)

    def project(self, points_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (N,2) and depth z (N,) of world points."""
        T = self.camera_from_world
        pc = points_world @ T[:3, :3].T + T[:3, 3]
        z = pc[:, 2]
        uv = (pc[:, :2] / np.where(np.abs(z) < 1e-12, 1e-12, z)[:, None]) * [self.K[0, 0], self.K[1, 1]] + self.K[:2, 2]
        return uv, z


def intrinsics(width: int, height: int, hfov_deg: float) -> np.ndarray:
    f = (width / 2) / np.tan(np.radians(hfov_deg) / 2)
    return np.array([[f, 0, width / 2], [0, f, height / 2], [0, 0, 1.0]])


def _wobble(rng: np.random.Generator, t: np.ndarray, dims: int) -> np.ndarray:
    """Smooth zero-mean noise in [-1, 1]: three sines per dimension at 0.3-1.6 Hz."""
    freq = rng.uniform(0.3, 1.6, (3, dims))
    phase = rng.uniform(0, 2 * np.pi, (3, dims))
    amp = np.array([0.5, 0.3, 0.2])[:, None]
    return np.sum(amp[None] * np.sin(2 * np.pi * freq[None] * t[:, None, None] + phase[None]), axis=1)


def handheld_path(eye, target, times: np.ndarray, width: int, height: int, hfov_deg: float,
                  shake_m: float, shake_deg: float, seed: int) -> list[Camera]:
    """One camera per time: looking from `eye` at `target`, wobbling by about shake_m and shake_deg."""
    rng = np.random.default_rng([seed, 7])
    K = intrinsics(width, height, hfov_deg)
    d_eye = shake_m * _wobble(rng, times, 3)
    d_rot = np.radians(shake_deg) * _wobble(rng, times, 3)
    cams = []
    for i in range(len(times)):
        T = look_at(np.asarray(eye, float) + d_eye[i], target)
        T[:3, :3] = T[:3, :3] @ Rotation.from_rotvec(d_rot[i]).as_matrix()
        cams.append(Camera(K, width, height, T))
    return cams
