"""Typed, frozen config of the `robot` section of params.yaml."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RobotConfig:
    # Drake discrete time step of the station plant [s].
    plant_dt: float = 1e-3
    # Period of the hybrid controller and of the Drake <-> MPM exchange [s].
    control_dt: float = 2e-3
    # Largest stable MPM time step for the materials at hand [s]; the MPM substeps per
    # exchange are ceil(control_dt / mpm_dt_max), so the MPM dt actually used is <= this.
    mpm_dt_max: float = 5e-4
    # Equation 2: p_cmd = k1 * p_sim + k2 * (f_measured - f_sim); k2 per world axis [m/N].
    k1: float = 1.0
    k2: tuple[float, float, float] = (0.0, 0.0, 3e-3)
    # First-order low-pass on the measured force before it enters equation 2 [s].
    force_filter_tau: float = 0.02
    # Largest admissible commanded offset k2*(f - f_sim) per axis [m]; bounds a wild sensor.
    max_force_offset: float = 0.03
    # Norm of the measured contact force that stops the arm (hold in place) and is reported [N].
    force_limit: float = 60.0
    # Joint-space PD(+I) gains of the inverse-dynamics controller (acceleration units).
    kp: float = 900.0
    kd: float = 60.0
    ki: float = 200.0
    # IK: tolerances (must stay inside 1 mm / 1 deg) and the clearance kept between the arms.
    ik_position_tol: float = 2e-4
    ik_angle_tol_deg: float = 0.2
    ik_min_distance: float = 0.01
    ik_restarts: int = 12
    ik_seed: int = 0
    # Differential IK: fraction of the Panda's joint velocity limits the streaming IK may use.
    diff_ik_velocity_scale: float = 0.8
    # Differential IK: gain [1/s] drawing the arm's self-motion towards a planned joint path (the program's)
    diff_ik_centering_gain: float = 20.0
    # Force/torque sensor mount between flange and tool [m].
    sensor_thickness: float = 0.035
    # Meshcat recording frame rate [Hz].
    meshcat_fps: float = 30.0

    def __post_init__(self) -> None:
        for name in ("plant_dt", "control_dt", "mpm_dt_max", "force_filter_tau", "force_limit",
                     "kp", "kd", "ik_position_tol", "ik_angle_tol_deg", "meshcat_fps",
                     "diff_ik_velocity_scale", "max_force_offset"):
            if not getattr(self, name) > 0:
                raise ValueError(f"robot.{name} must be > 0, got {getattr(self, name)!r}")
        if self.diff_ik_centering_gain < 0:
            raise ValueError(f"robot.diff_ik_centering_gain must be >= 0, got {self.diff_ik_centering_gain!r}")
        if self.ki < 0 or self.ik_min_distance < 0 or self.ik_restarts < 1:
            raise ValueError("robot.ki and robot.ik_min_distance must be >= 0, robot.ik_restarts >= 1")
        ratio = self.control_dt / self.plant_dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(f"robot.control_dt ({self.control_dt}) must be a whole multiple of "
                             f"robot.plant_dt ({self.plant_dt})")
        if len(self.k2) != 3:
            raise ValueError(f"robot.k2 must have 3 entries (world x, y, z), got {self.k2!r}")
        if self.ik_position_tol > 1e-3 or self.ik_angle_tol_deg > 1.0:
            raise ValueError("robot.ik_position_tol must be <= 1e-3 m and robot.ik_angle_tol_deg <= 1 deg")

    @property
    def mpm_substeps(self) -> int:
        """MPM substeps per Drake <-> MPM exchange, from the two time steps (where the material's
        stable time step does not bind; the co-simulation uses ``mpm_substeps_at``)."""
        return self.mpm_substeps_at(float("inf"))

    def mpm_substeps_at(self, stable_dt: float) -> int:
        """MPM substeps per exchange when the MPM step must also stay under ``stable_dt``
        (psag.sim.stable_dt of the world's materials and grid)."""
        return mpm_substeps(self.control_dt, min(self.mpm_dt_max, stable_dt))


def load_robot_config(params_path="params.yaml", profile: str | None = None) -> RobotConfig:
    """The `robot` section of params.yaml (profile applied) as a RobotConfig."""
    from psag.config import load_config
    return load_config("robot", RobotConfig, params_path, profile)


def mpm_substeps(exchange_dt: float, mpm_dt_max: float) -> int:
    """Smallest number of MPM substeps whose dt (exchange_dt / n) does not exceed mpm_dt_max."""
    if exchange_dt <= 0 or mpm_dt_max <= 0:
        raise ValueError(f"time steps must be > 0, got exchange {exchange_dt}, mpm {mpm_dt_max}")
    n = int(-(-exchange_dt // mpm_dt_max))
    # Guard against round-off making n one too big when the ratio is a whole number.
    if n > 1 and exchange_dt / (n - 1) <= mpm_dt_max * (1 + 1e-9):
        n -= 1
    return max(n, 1)
