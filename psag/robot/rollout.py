"""Closed-loop rollout of a station: Drake plant (arms, tools), per-arm joint-space PD
(inverse dynamics) controllers, the hybrid motion-force controller of each tool arm, the
force/torque sensors and, optionally, the MPM world (co-simulation). Records joint positions,
tool poses, commanded and measured wrenches (Parquet via psag.robot.records) and a Meshcat
recording (self-contained HTML).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from psag.robot.config import RobotConfig
from psag.robot.hybrid import StopReport, make_hybrid_controller
from psag.robot.plan import ToolPlan
from psag.robot.scenario import Scenario
from psag.robot.sensor import make_ft_sensor
from psag.robot.station import arm_control_plant, build_station


@dataclass
class ArmLog:
    arm: str
    tool: str | None
    t: np.ndarray
    q: np.ndarray                      # (T, 7) measured joint positions
    q_desired: np.ndarray              # (T, 7)
    tool_pos: np.ndarray | None = None  # (T, 3)
    tool_quat: np.ndarray | None = None  # (T, 4) w, x, y, z
    p_sim: np.ndarray | None = None     # (T, 3) planned position
    p_cmd: np.ndarray | None = None     # (T, 3) equation 2's commanded position
    f_sim: np.ndarray | None = None     # (T, 3) planned force
    wrench_measured: np.ndarray | None = None  # (T, 6) sensor: force, torque on the tool (world)
    wrench_engine: np.ndarray | None = None    # (T, 6) the MPM engine's own wrench on the tool
    stopped: np.ndarray | None = None   # (T,) bool


@dataclass
class RolloutResult:
    scenario: str
    duration: float
    wall_time: float
    arms: dict[str, ArmLog]
    stops: dict[str, StopReport]
    meshcat_html: str | None = None
    mpm_substeps: int | None = None
    extra: dict = field(default_factory=dict)

    @property
    def real_time_factor(self) -> float:
        return self.duration / self.wall_time


def build_diagram(scenario: Scenario, cfg: RobotConfig, plans: dict[str, ToolPlan] | None = None,
                  mpm=None, meshcat=None):
    """The closed-loop diagram. `plans` maps tool name -> ToolPlan (tools without a plan hold their
    start pose, planned force zero). `mpm` is a psag.robot.cosim.MpmCoupling or None."""
    from pydrake.systems.controllers import InverseDynamicsController
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

    plans = dict(plans or {})
    tools_held = {a.holds for a in scenario.arms if a.holds}
    unknown = sorted(set(plans) - tools_held)
    if unknown:
        raise ValueError(f"plans for tool(s) {unknown} that no arm of {scenario.name} holds ({sorted(tools_held)})")
    builder = DiagramBuilder()
    st = build_station(scenario, cfg, builder)
    plant = st.plant
    h = {"station": st, "controllers": {}, "hybrid": {}, "sensors": {}, "logs": {}}
    period = cfg.control_dt
    for name, arm in st.arms.items():
        cplant, _, _ = arm_control_plant(scenario, name, cfg)
        idc = builder.AddSystem(InverseDynamicsController(cplant, [cfg.kp] * 7, [cfg.ki] * 7, [cfg.kd] * 7, False))
        idc.set_name(f"{name}_pd")
        builder.Connect(plant.get_state_output_port(arm.model), idc.get_input_port_estimated_state())
        builder.Connect(idc.get_output_port_control(), plant.get_actuation_input_port(arm.model))
        h["controllers"][name] = idc
        logs = {"x": LogVectorOutput(plant.get_state_output_port(arm.model), builder, period)}
        if arm.tool is None:
            src = builder.AddSystem(ConstantVectorSource(np.concatenate([arm.q0, np.zeros(7)])))
            builder.Connect(src.get_output_port(), idc.get_input_port_desired_state())
            logs["xd"] = LogVectorOutput(src.get_output_port(), builder, period)
        else:
            sensor = builder.AddSystem(make_ft_sensor(plant, arm.sensor_joint, arm.tool_body))
            sensor.set_name(f"{name}_ft_sensor")
            builder.Connect(plant.get_reaction_forces_output_port(), sensor.get_input_port(0))
            builder.Connect(plant.get_body_poses_output_port(), sensor.get_input_port(1))
            builder.Connect(plant.get_body_spatial_accelerations_output_port(), sensor.get_input_port(2))
            plan = plans.get(arm.tool.name) or _hold_plan(st, arm, scenario)
            hyb = builder.AddSystem(make_hybrid_controller(scenario, name, plan, cfg, arm.q0))
            hyb.set_name(f"{name}_hybrid")
            builder.Connect(sensor.get_output_port(0), hyb.GetInputPort("measured_wrench"))
            builder.Connect(plant.get_state_output_port(arm.model), hyb.GetInputPort("arm_state"))
            builder.Connect(hyb.GetOutputPort("desired_state"), idc.get_input_port_desired_state())
            h["sensors"][name], h["hybrid"][name] = sensor, hyb
            logs["xd"] = LogVectorOutput(hyb.GetOutputPort("desired_state"), builder, period)
            logs["wrench"] = LogVectorOutput(sensor.get_output_port(0), builder, period)
            logs["p_cmd"] = LogVectorOutput(hyb.GetOutputPort("commanded_position"), builder, period)
            logs["stopped"] = LogVectorOutput(hyb.GetOutputPort("stopped"), builder, period)
            h.setdefault("plans", {})[name] = plan
        h["logs"][name] = logs
    if mpm is not None:
        world = mpm.add_to(builder, st)
        h["mpm"] = world
        h["logs"]["__mpm__"] = {"wrench": LogVectorOutput(world.GetOutputPort("engine_wrench"), builder, period)}
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
        params = MeshcatVisualizerParams()
        params.role = Role.kIllustration
        params.publish_period = 1.0 / cfg.meshcat_fps
        h["visualizer"] = MeshcatVisualizer.AddToBuilder(builder, st.scene_graph, meshcat, params)
    diagram = builder.Build()
    return diagram, h


def _hold_plan(st, arm, scenario) -> ToolPlan:
    from psag.robot.ik import DiffIK
    X = DiffIK(scenario, arm.name, st.cfg).tool_pose(arm.q0)
    return ToolPlan.hold(arm.tool.name, X.translation(), X.rotation().ToQuaternion().wxyz(), duration=1.0)


class _MeshcatNoise(logging.Filter):
    """Drops two Meshcat messages a batch user can't act on: the server's address (the recording goes
    to meshcat.html, nobody connects during a batch) and the missing .mtl files of the installed Panda
    meshes (pybullet_data ships none: the arms are drawn without materials)."""

    def filter(self, record: logging.LogRecord) -> bool:
        msg = record.getMessage()
        return not (msg.startswith("Meshcat listening") or "could not open; no materials" in msg)


_MESHCAT_NOISE = _MeshcatNoise()


def run_rollout(scenario: Scenario, cfg: RobotConfig, duration: float, plans=None, mpm=None,
                meshcat_html: str | None = None, progress: bool = True, keep_failure: bool = False) -> RolloutResult:
    """Simulate `duration` seconds; with `meshcat_html` a recording is written there (atomically).
    With `keep_failure` a failure while advancing (psag.sim.SimulationDiverged in the MPM world)
    ends the rollout where it happened instead of raising: the result holds the logs up to then,
    `extra["failure"]` the exception and `extra["failure_time"]` the time."""
    import time
    from pydrake.systems.analysis import Simulator
    from tqdm import tqdm

    meshcat = None
    if meshcat_html:
        from pydrake.geometry import Meshcat
        drake_log = logging.getLogger("drake")  # pydrake routes its C++ log here
        if _MESHCAT_NOISE not in drake_log.filters:
            drake_log.addFilter(_MESHCAT_NOISE)
        meshcat = Meshcat()
    diagram, h = build_diagram(scenario, cfg, plans, mpm, meshcat)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    if "visualizer" in h:
        h["visualizer"].StartRecording(False)
    simulator.Initialize()
    t0 = time.perf_counter()
    n_chunks = max(1, int(round(duration / 0.05)))
    snapshots = []  # MPM particles at chunk ends, for the Meshcat recording
    failure = None
    for k in tqdm(range(1, n_chunks + 1), desc=f"rollout {scenario.name}", unit="chunk", disable=not progress,
                  leave=False):
        try:
            simulator.AdvanceTo(duration * k / n_chunks)
        except Exception as e:  # e.g. psag.sim.SimulationDiverged from the MPM world
            if not keep_failure:
                raise RuntimeError(f"rollout of {scenario.name} failed at t = {context.get_time():.3f} s: "
                                   f"{type(e).__name__}: {e}") from e
            failure = (e, float(context.get_time()))
            break
        if meshcat is not None and "mpm" in h:
            snapshots.append((context.get_time(), h["mpm"].sim.state().x.copy()))
    wall = time.perf_counter() - t0
    html_path = None
    if meshcat is not None:
        h["visualizer"].StopRecording()
        if snapshots:
            _add_particle_snapshots(meshcat, h["visualizer"].get_mutable_recording(), snapshots, cfg.meshcat_fps)
        h["visualizer"].PublishRecording()
        from psag.contracts import write_text
        html_path = str(write_text(meshcat_html, meshcat.StaticHtml()))
    result = _collect(scenario, cfg, diagram, context, h, duration, wall)
    result.meshcat_html = html_path
    for rep in result.stops.values():
        if rep.stopped:
            logging.getLogger(__name__).warning("%s: %s", scenario.name, rep.message())
    if mpm is not None:
        result.mpm_substeps = mpm.substeps
        engine = getattr(h["mpm"], "sim", None)     # the MPM world's simulator (a stand-in world may have none)
        if engine is not None:
            result.extra["mpm_state"] = engine.state()
    if failure is not None:
        result.extra["failure"], result.extra["failure_time"] = failure
    return result


def _add_particle_snapshots(meshcat, animation, snapshots, fps: float) -> None:
    """MPM particles as point clouds, each one visible from its time until the next snapshot."""
    from pydrake.geometry import Rgba
    from pydrake.perception import PointCloud
    times = [t for t, _ in snapshots]
    for i, (t, x) in enumerate(snapshots):
        cloud = PointCloud(len(x))
        cloud.mutable_xyzs()[:] = x.T.astype(np.float32)
        path = f"/mpm/particles_{i:03d}"
        meshcat.SetObject(path, cloud, point_size=0.004, rgba=Rgba(0.85, 0.45, 0.2, 1.0))
        for frame in range(int(round(times[-1] * fps)) + 1):
            ft = frame / fps
            current = max([j for j, tj in enumerate(times) if tj <= ft] or [0])
            animation.SetProperty(frame, path, "visible", current == i)


def _collect(scenario, cfg, diagram, context, h, duration, wall) -> RolloutResult:
    st = h["station"]
    arms, stops = {}, {}
    mpm_log = h["logs"].get("__mpm__")
    mpm_w = None
    if mpm_log is not None:
        mpm_w = mpm_log["wrench"].FindLog(context).data().T
    for name, arm in st.arms.items():
        logs = h["logs"][name]
        lx = logs["x"].FindLog(context)
        t = lx.sample_times()
        q = lx.data().T[:, :7]
        qd = logs["xd"].FindLog(context).data().T[:, :7]
        log = ArmLog(name, arm.tool.name if arm.tool else None, t, q, _align(qd, len(t)))
        if arm.tool is not None:
            from psag.robot.ik import DiffIK
            fk = DiffIK(scenario, name, cfg)
            poses = [fk.tool_pose(qi) for qi in q]
            log.tool_pos = np.array([X.translation() for X in poses])
            log.tool_quat = np.array([X.rotation().ToQuaternion().wxyz() for X in poses])
            plan = h["plans"][name]
            ps = [plan.at(ti) for ti in t]
            log.p_sim = np.array([p[0] for p in ps])
            log.f_sim = np.array([p[2] for p in ps])
            log.p_cmd = _align(logs["p_cmd"].FindLog(context).data().T, len(t))
            log.wrench_measured = _align(logs["wrench"].FindLog(context).data().T, len(t))
            log.stopped = _align(logs["stopped"].FindLog(context).data().T, len(t))[:, 0] > 0.5
            if mpm_w is not None:
                j = h["mpm"].tool_slot(arm.tool.name)
                log.wrench_engine = _align(mpm_w[:, 6 * j:6 * j + 6], len(t))
            hyb = h["hybrid"][name]
            stops[name] = hyb.report(hyb.GetMyContextFromRoot(context))
        arms[name] = log
    return RolloutResult(scenario.name, duration, wall, arms, stops)


def _align(a: np.ndarray, n: int) -> np.ndarray:
    """Loggers of one period may differ by one sample; keep the first n (pad by repeating)."""
    if len(a) >= n:
        return a[:n]
    return np.concatenate([a, np.repeat(a[-1:], n - len(a), 0)], 0)
