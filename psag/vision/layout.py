"""Procedurally randomised tabletop scenes for training, and the check that none copies a corpus scene.

A layout is drawn from its seed alone: a table, maybe a board, one to three foods (as particles, as
the corpus renders material bodies: whole, cut into pieces or squashed; or as plain meshes, as the
corpus's decorations), a tool held by a hand or lying down, maybe a second hand, a container with
liquid, distractors, a camera looking at the board from a random pose with a random focal length,
and a random light. Sizes are drawn around each kind builder's defaults (psag.corpus.objects),
colours around its default colour or anywhere. `near_copy` compares a layout with a scene spec.
"""
from __future__ import annotations

import inspect
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from psag.corpus.objects import KINDS
from psag.corpus.scene import SceneSpec

FOODS = ("avocado", "cucumber", "tomato", "banana", "dough", "pizza")
TOOLS = ("knife", "slicer", "rolling_pin", "carton")
DISTRACTORS = ("apple", "mug", "bottle", "cup", "tomato", "banana", "cucumber", "avocado", "carton")
_COLOR_KEYS = ("color", "handle_color", "skin", "flesh", "crust", "sauce", "cheese")
_NOT_SIZES = set(_COLOR_KEYS) | {"level", "axes"}


@dataclass
class Thing:
    """One object of a layout: a kind's geometry at a world pose (hands: closure and grasp radius)."""
    name: str
    kind: str                          # a corpus kind or "hand"
    pose: np.ndarray                   # 4x4 world from object
    size: dict = field(default_factory=dict)
    particles: bool = False            # rendered as a particle body (material), else as its mesh
    pieces: int = 1                    # particle bodies: cut into this many pieces
    squash: float = 1.0                # particle bodies: height factor (rolled dough, pressed pizza)
    closure: float = 0.0               # hands
    grasp_radius: float = 0.02         # hands
    fills: str | None = None           # liquids: the container whose cavity they fill; pits: their fruit;
                                       # hands: the tool whose handle they grasp
    stream: bool = False               # liquids: also a falling stream from the container's lip


@dataclass(frozen=True)
class View:
    eye: np.ndarray
    target: np.ndarray
    hfov_deg: float
    roll_deg: float


@dataclass
class Layout:
    seed: int
    things: list[Thing]
    views: list[View]                  # cameras looking at it (one image each)
    light: np.ndarray
    spacing_m: float                   # particle lattice spacing of the particle bodies
    jpeg_quality: int                  # the image is compressed as a video codec would

    def kinds(self) -> list[str]:
        return sorted(t.kind for t in self.things)


def _defaults(kind: str) -> dict:
    sig = inspect.signature(KINDS[kind])
    return {k: p.default for k, p in sig.parameters.items() if k != "rng"}


def draw_size(kind: str, rng: np.random.Generator, lo: float = 0.75, hi: float = 1.35) -> dict:
    """Size parameters around the builder's defaults (every length by its own factor) and colours
    around the defaults (70%) or anywhere (30%)."""
    out = {}
    for k, v in _defaults(kind).items():
        if k in _COLOR_KEYS and v is not None:
            base = np.asarray(v, float)
            c = base * rng.uniform(0.75, 1.25, 3) if rng.random() < 0.7 else rng.uniform(0.05, 0.95, 3)
            out[k] = tuple(float(x) for x in np.clip(c, 0.02, 0.98))
        elif k in _NOT_SIZES or v is None:
            continue
        elif isinstance(v, tuple):
            out[k] = tuple(float(x) * rng.uniform(lo, hi) for x in v)
        elif isinstance(v, (int, float)):
            out[k] = float(v) * rng.uniform(lo, hi)
    if kind in ("knife", "slicer"):       # the corpus thickens blades to what its grid resolves
        out["thickness"] = rng.uniform(0.004, 0.014)
    if kind == "knife":
        out["thickness"] = min(out["thickness"], 0.3 * out["blade_height"])
    if kind in ("cup", "carton"):
        lim = 0.3 * (out["radius"] if kind == "cup" else min(out["half"][:2]))
        out["wall"] = min(max(out["wall"], 0.005), lim)
    if kind == "slicer":
        out["bevel"] = min(out["bevel"], 0.5 * out["radius"])
    return out


def _pose(pos, rot: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rot
    T[:3, 3] = pos
    return T


def _yaw(rng) -> np.ndarray:
    return Rotation.from_euler("z", rng.uniform(-np.pi, np.pi)).as_matrix()


def draw_layout(seed: int, hfov_deg=(40.0, 70.0), views: int = 1) -> Layout:
    """The layout of training scene `seed` (a pure function of the seed)."""
    rng = np.random.default_rng([seed, 31337])
    things: list[Thing] = []
    table_size = draw_size("table", rng, 0.9, 1.4)
    things.append(Thing("table", "table", np.eye(4), table_size))
    centre = np.array([rng.uniform(-0.08, 0.08), rng.uniform(-0.06, 0.06)])
    top = 0.0
    if rng.random() < 0.8:
        bs = draw_size("board", rng)
        things.append(Thing("board", "board", _pose((*centre, bs["thickness"]), _yaw(rng)), bs))
        top = bs["thickness"]
    # the task group on the board: foods (material bodies as the corpus renders them), a tool, hands
    n_food = int(rng.choice([1, 1, 2, 3]))
    foods = []
    for i in range(n_food):
        kind = str(rng.choice(FOODS))
        xy = centre + rng.normal(0, 0.05, 2) if i else centre + rng.normal(0, 0.015, 2)
        rot = _yaw(rng)
        if kind == "avocado" and rng.random() < 0.5:     # held up as in the corpus's cut
            z = top + rng.uniform(0.04, 0.17)
        else:
            z = None                                       # rests on the support
        t = Thing(f"food{i}", kind, _pose((*xy, 0.0), rot), draw_size(kind, rng), particles=rng.random() < 0.85,
                  pieces=int(rng.choice([1, 1, 2, 2, 3, 4])), squash=float(rng.uniform(0.35, 1.0))
                  if kind in ("dough", "pizza") and rng.random() < 0.5 else 1.0)
        t.pose[2, 3] = np.nan if z is None else z          # resolved by rest_on once the mesh is built
        things.append(t)
        foods.append(t)
        if kind == "avocado" and t.pieces >= 2 and rng.random() < 0.7:
            things.append(Thing(f"pit{i}", "pit", t.pose.copy(), {"radius": float(rng.uniform(0.012, 0.02))},
                                fills=t.name))     # at the avocado's centre, between its pieces
    if rng.random() < 0.9:
        kind = str(rng.choice(TOOLS))
        size = draw_size(kind, rng)
        held = rng.random() < 0.8
        food = foods[0]
        if held:   # somewhere above the first food, any orientation near the task's
            pos = np.r_[food.pose[:2, 3] + rng.normal(0, 0.04, 2), top + rng.uniform(0.03, 0.2)]
            rot = Rotation.from_euler("xyz", [rng.normal(0, 25), rng.normal(0, 25) + rng.choice([0, -90, 90]) * (kind == "knife"),
                                              rng.uniform(-180, 180)], degrees=True).as_matrix()
            tool = Thing("tool", kind, _pose(pos, rot), size)
        else:
            xy = centre + rng.uniform(-0.25, 0.25, 2)
            tool = Thing("tool", kind, _pose((*xy, np.nan), _yaw(rng)), size)
        things.append(tool)
        if kind == "carton" and rng.random() < 0.7:
            things.append(Thing("liquid", "liquid", tool.pose.copy(), draw_size("liquid", rng), particles=True,
                                fills="tool", stream=held and rng.random() < 0.6))
        if held:
            things.append(Thing("hand0", "hand", tool.pose.copy(), closure=float(rng.uniform(0.6, 1.0))))
            things[-1].fills = "tool"          # the hand grasps the tool's handle frame
    if rng.random() < 0.45:                    # another hand, open or half closed, near the food
        f = foods[int(rng.integers(len(foods)))]
        pos = np.r_[f.pose[:2, 3] + rng.normal(0, 0.06, 2), top + rng.uniform(0.02, 0.2)]
        rot = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
        things.append(Thing("hand1", "hand", _pose(pos, rot), closure=float(rng.uniform(0.0, 0.8)),
                            grasp_radius=float(rng.uniform(0.015, 0.035))))
    if rng.random() < 0.3:                     # a cup with liquid
        xy = centre + rng.uniform(-0.2, 0.2, 2)
        things.append(Thing("cup", "cup", _pose((*xy, np.nan), _yaw(rng)), draw_size("cup", rng)))
        if rng.random() < 0.7:
            things.append(Thing("cup_liquid", "liquid", things[-1].pose.copy(), draw_size("liquid", rng),
                                particles=True, fills="cup"))
    for i in range(int(rng.integers(0, 4))):   # distractors on the table, away from the board
        kind = str(rng.choice(DISTRACTORS))
        ang, r = rng.uniform(-np.pi, np.pi), rng.uniform(0.15, 0.32)
        xy = centre + r * np.array([np.cos(ang), np.sin(ang)])
        things.append(Thing(f"other{i}", kind, _pose((*xy, np.nan), _yaw(rng)), draw_size(kind, rng)))
    cams = []
    for _ in range(views):
        target = np.r_[centre + rng.normal(0, 0.03, 2), top + rng.uniform(0.0, 0.12)]
        az, el = np.radians(rng.uniform(-150, -10)), np.radians(rng.uniform(20, 62))
        dist = rng.uniform(0.3, 0.62)
        eye = target + dist * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        cams.append(View(eye, target, float(rng.uniform(*hfov_deg)), float(rng.normal(0, 4))))
    light = np.array([rng.uniform(-0.8, 0.8), rng.uniform(-0.8, 0.8), -1.0])
    return Layout(seed, things, cams, light, float(rng.uniform(0.0025, 0.005)), int(rng.integers(55, 96)))


def near_copy(layout: Layout, spec: SceneSpec, layout_m: float, camera_m: float) -> bool:
    """Whether `layout` copies `spec`: the same kinds, every spec object within layout_m of a
    layout object of its kind (one to one, greedy) and some view's eye and target within camera_m."""
    spec_kinds = sorted(o.kind for o in spec.objects)
    if spec_kinds != layout.kinds():
        return False
    eye, target = np.asarray(spec.camera.eye, float), np.asarray(spec.camera.target, float)
    if not any(np.linalg.norm(v.eye - eye) <= camera_m and np.linalg.norm(v.target - target) <= camera_m
               for v in layout.views):
        return False
    free = list(layout.things)
    for o in spec.objects:
        cands = [t for t in free if t.kind == o.kind]
        d = [np.linalg.norm(np.nan_to_num(t.pose[:3, 3]) - np.asarray(o.pos, float)) for t in cands]
        j = int(np.argmin(d))
        if d[j] > layout_m:
            return False
        free.remove(cands[j])
    return True
