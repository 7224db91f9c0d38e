"""TransferConfig: the `transfer` section of params.yaml after the profile is applied.

`scenes` are the novel-object test scenes (psag/corpus/scenes/test/); each is paired with the
demonstration video of its task (`videos`, task -> video id) whose PSAG transfers. `tools` is the
robot's tool mount per tool category: where the robot's tool frame (psag/robot/scenarios, the
frame the IK drives) sits in the category frame the PSAG poses the tool in.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from psag.corpus.cell import CellConfig
from psag.ground.config import GroundConfig
from psag.robot.config import RobotConfig
from psag.transfer.scene_model import SegmentConfig

TEST_SCENES = ("cutting_avocado_firm", "cutting_avocado_large", "cutting_vegetable_banana", "cutting_vegetable_tomato",
               "pouring_liquid_tall_cup", "pouring_liquid_viscous", "rolling_dough_large", "rolling_dough_stiff",
               "slicing_pizza_flatbread", "slicing_pizza_large")
SCENARIOS = {"cutting_avocado": "cut_avocado", "cutting_vegetable": "cut_vegetable", "pouring_liquid": "pour_liquid",
             "rolling_dough": "roll_dough", "slicing_pizza": "slice_pizza"}


@dataclass(frozen=True)
class ToolMount:
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)      # robot tool origin in the category frame (m)
    rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)  # its axes (extrinsic xyz, deg)
    # a tool round about this category axis (a roller): its turning about it is not the robot's to follow
    spin_axis: tuple[float, float, float] | None = None
    # the robot's tool is round about this axis of its own (robot tool) frame through its origin (the carton's
    # cylinder, its liquid centred on it): the pose IK may turn it about that axis to reach a key pose
    ik_free_axis: tuple[float, float, float] | None = None


def _default_tools() -> dict[str, ToolMount]:
    # knife: the robot's blade box is centred 3 cm above its edge, its z pointing from the flange to the edge;
    # rolling pin and slicer: the roller / wheel axis through the origin, z away from the flange (down);
    # carton: the robot's carton is centred 3.5 cm behind and 9 cm below the pouring lip; a cylinder about its
    # tool z (it pours over whichever rim point is lowest), so the IK may turn it about that axis
    return {"knife": ToolMount((0.0, 0.0, 0.03), (180.0, 0.0, 0.0)),
            "rolling_pin": ToolMount((0.0, 0.0, 0.0), (180.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
            "slicer": ToolMount((0.0, 0.0, 0.0), (180.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
            "carton": ToolMount((-0.035, 0.0, -0.09), (0.0, 0.0, 0.0), None, (0.0, 0.0, 1.0))}


@dataclass(frozen=True)
class TransferConfig:
    scenes: tuple[str, ...] = TEST_SCENES
    videos: dict[str, str] = field(default_factory=lambda: {t: t for t in SCENARIOS})
    seed: int = 0
    # graph: data/graph/<video>/ (no forces); graph_gt: the upper bound of ground-truth perception;
    # ground: data/ground/<video>/ (the grounded PSAG)
    psag_source: str = "graph"
    cell: CellConfig = CellConfig()
    segment: SegmentConfig = SegmentConfig()
    robot: RobotConfig = RobotConfig()
    reoptimise: bool = False                # Eq. 1 again on the transferred PSAG (psag.ground) before the program
    ground: GroundConfig = GroundConfig()   # its settings (the ground stage's, at the cell's scale)
    tools: dict[str, ToolMount] = field(default_factory=_default_tools)
    min_tags: int = 4                       # a camera seeing fewer board tags stays uncalibrated (and unused)
    # tools that hold the object (the other arm's): where the held object's CoM sits in the tool frame
    holders: dict[str, tuple[float, float, float]] = field(default_factory=lambda: {"avocado_holder": (0.0, 0.0, 0.01)})
    max_tool_speed_m_s: float = 0.2         # the program is slowed (one factor) to keep the tool within these
    max_tool_rate_deg_s: float = 45.0
    key_stride: int = 1                     # every key_stride-th PSAG frame is a pose-IK key pose
    match_m: float = 0.05                   # evaluation: a fitted object this near a true one is its estimate
    round_tol: float = 0.12                 # evaluation: extents this close make a symmetric pair of axes

    def __post_init__(self) -> None:
        unknown = sorted(set(self.scenes) - set(TEST_SCENES))
        if not self.scenes or unknown:
            raise ValueError(f"scenes: unknown test scene {unknown[0]!r} (known: {list(TEST_SCENES)})" if unknown
                             else "scenes: at least one test scene")
        bad = sorted(set(self.videos) - set(SCENARIOS))
        if bad:
            raise ValueError(f"videos: {bad[0]!r} is not a task (tasks: {sorted(SCENARIOS)})")
        if self.psag_source not in ("graph", "graph_gt", "ground"):
            raise ValueError(f"psag_source must be 'graph', 'graph_gt' or 'ground', got {self.psag_source!r}")
        if self.key_stride < 1 or not (self.match_m > 0 and math.isfinite(self.match_m)):
            raise ValueError("key_stride must be >= 1 and match_m positive")
