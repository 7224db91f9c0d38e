"""Rolling-pin press-and-stroke on an elastic block (the roll_dough station).

The plan is made the way the pipeline makes one: the MPM engine alone (the digital twin) moves
the pin along a geometric path (descend onto the block, press, stroke along x) and reports the
force of the material on the pin: that gives (p_sim, f_sim) of equation 2. The execution is the
co-simulation of the arm holding the pin against a block that may differ from the twin (another
Young's modulus), with the hybrid controller closing the loop on the sensor.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from psag.robot.config import RobotConfig
from psag.robot.cosim import MpmCoupling
from psag.robot.plan import ToolPlan

TOOL = "rolling_pin"


@dataclass(frozen=True)
class PressStroke:
    E: float = 3.0e4                 # Young's modulus of the block [Pa]
    nu: float = 0.3
    density: float = 1000.0
    half_extents: tuple = (0.08, 0.06, 0.02)
    center_xy: tuple = (0.5, 0.0)
    floor_z: float = 0.02           # board top
    depth: float = 0.004            # planned indentation of the pin into the block [m]
    x_start: float = 0.5            # the pin's start pose in roll_dough.yaml is (0.5, 0, 0.1)
    x_end: float = 0.55
    t_descend: float = 0.25         # from 1.5 cm above the block down to the planned depth
    t_settle: float = 0.25          # press in place
    t_stroke: float = 0.6
    t_end_hold: float = 0.2
    res: int = 20
    damping: float = 10.0           # grid damping of the MPM world (quasi-static pressing)
    radius: float = 0.025           # the pin's radius in roll_dough.yaml

    @property
    def duration(self) -> float:
        return self.t_descend + self.t_settle + self.t_stroke + self.t_end_hold

    @property
    def top_z(self) -> float:
        return self.floor_z + 2 * self.half_extents[2]

    def stroke_window(self) -> tuple[float, float]:
        """Times of the steady part of the stroke (after the first sixth of it)."""
        t0 = self.t_descend + self.t_settle
        return t0 + self.t_stroke / 6, t0 + self.t_stroke

    def path(self, t: np.ndarray, quat) -> tuple[np.ndarray, np.ndarray]:
        """Planned pin position (T, 3) and orientation (T, 4)."""
        t = np.asarray(t, float)
        z_hi = self.top_z + self.radius + 0.015
        z_lo = self.top_z + self.radius - self.depth
        s_d = np.clip(t / self.t_descend, 0, 1)
        z = z_hi + (z_lo - z_hi) * (3 * s_d ** 2 - 2 * s_d ** 3)
        t0 = self.t_descend + self.t_settle
        s = np.clip((t - t0) / self.t_stroke, 0, 1)
        x = self.x_start + (self.x_end - self.x_start) * s
        pos = np.stack([x, np.full_like(t, self.center_xy[1]), z], 1)
        return pos, np.repeat(np.asarray(quat, float)[None], len(t), 0)

    def box(self, dx_cells: int = 3):
        he = np.asarray(self.half_extents)
        cx, cy = self.center_xy
        m = 0.05  # margin beyond the block: the wall layer (3 cells) plus room to deform
        dx = 2 * (he[0] + m) / self.res
        lo = (cx - he[0] - m, cy - he[1] - m, self.floor_z - dx_cells * dx)
        hi = (cx + he[0] + m, cy + he[1] + m, self.top_z + 2 * self.radius + 0.04)
        return lo, hi, dx

    def block(self, E: float | None = None):
        import psag.sim as sim
        mat = sim.Material("elastic_block", "elastic", self.density, E or self.E, self.nu)
        _, _, dx = self.box()
        he = self.half_extents
        shape = sim.Shape.box(he)
        pos = (self.center_xy[0], self.center_xy[1], self.floor_z + he[2])
        return sim.ParticleBody.fill("block", mat, shape, pos=pos, spacing=dx / 2)

    def coupling(self, E: float | None = None) -> MpmCoupling:
        lo, hi, _ = self.box()
        return MpmCoupling([self.block(E)], lo, hi, self.res, tools=[TOOL], damping=self.damping)


def twin_plan(ps: PressStroke, scenario, cfg: RobotConfig, quat, smooth: float = 0.03,
              progress: bool = False, device: str = "cpu") -> tuple[ToolPlan, dict]:
    """Run the pin along the path in the MPM engine alone; the plan is (path, engine force).

    The force is smoothed by a centred moving average of `smooth` seconds (MPM contact forces
    flicker as the pin crosses grid cells). Returns the plan and the raw engine record.
    """
    from tqdm import tqdm
    import time
    coupling = ps.coupling()
    coupling.device = device
    dt = cfg.control_dt
    n = int(round(ps.duration / dt))
    t = np.arange(n + 1) * dt
    pos, quats = ps.path(t, quat)
    sim_ = coupling.make_simulator(scenario, cfg, {TOOL: (pos[0], quats[0])})
    t0 = time.perf_counter()
    force = np.zeros((n + 1, 3))
    wrench = np.zeros((n, 6))
    for k in tqdm(range(n), desc="twin plan (MPM)", disable=not progress, leave=False):
        v = (pos[k + 1] - pos[k]) / dt
        r = sim_.step(np.concatenate([v, np.zeros(3)])[None])
        wrench[k] = r.wrench[sim_.collider_names.index(TOOL)]
    wall = time.perf_counter() - t0
    # The wrench of step k belongs to the motion over [t_k, t_k+1]: sample it at the step's end.
    force[1:] = wrench[:, :3]
    w = max(1, int(round(smooth / dt)))
    kernel = np.ones(w) / w
    smoothed = np.stack([np.convolve(np.pad(force[:, i], (w // 2, w - 1 - w // 2), mode="edge"), kernel, "valid")
                         for i in range(3)], 1)
    plan = ToolPlan(TOOL, t, pos, quats, smoothed)
    return plan, {"t": t, "force_raw": force, "wrench": wrench, "substeps": coupling.substeps,
                  "wall_s": wall, "n_particles": int(sim_.n)}


def execute(ps: PressStroke, station_scenario, cfg: RobotConfig, plan: ToolPlan, E: float | None = None,
            meshcat_html: str | None = None, progress: bool = False):
    """Co-simulate the arm holding the pin against a block of Young's modulus E (default: the twin's)."""
    from psag.robot.rollout import run_rollout
    return run_rollout(station_scenario, cfg, ps.duration, plans={TOOL: plan}, mpm=ps.coupling(E),
                       meshcat_html=meshcat_html, progress=progress)
