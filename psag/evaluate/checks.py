"""Task success as the paper defines it (Sec. IV-A), as code on one method's rollout of one trial.

    judge(task, outcome_dir, bounds) -> Verdict(success, cause, numbers, detail)

It reads only the outcome files of the execute contract (psag.evaluate.outcome). A run that did not
complete (no program, unreachable, diverged, force limit, error) fails with its status as the cause.
Otherwise every check of the task runs, in the order below; the first that fails is the cause and
`numbers["failed"]` lists all that failed:

- cutting_avocado: `entered_pit` (the knife came nearer the pit than the bound at some step, or
  material ended inside the pit), `pieces` (not two pieces)
- cutting_vegetable: `pieces`, `rough_cut` (the cut surface, taken where the two pieces met in the
  first state, strays from its best-fit plane by more RMS than the bound), `board_force` (peak
  tool-board force)
- pouring_liquid: `spill` (mass outside every container), `not_poured` (too little in the cup)
- rolling_dough: `pieces` (separated), `lost_contact` (share of the plan's contact steps with the
  tool on the dough), `not_flat` (height reduced too little)
- slicing_pizza: `torn` (crumb mass), `pieces` (not two main parts), `tool_force` (peak force on the slicer)

Pieces and the height are the corpus's own (psag.sim.observables.point_components, height_extent;
the cavity test is observables.inside_cavity), so a demonstration and a robot trial are judged alike.
"""
from __future__ import annotations

import pathlib
from dataclasses import dataclass, field

import numpy as np

import psag.sim as sim
from psag.evaluate import outcome as O
from psag.evaluate.config import TASKS, SuccessBounds
from psag.sim.kernels import eval_shape_sdf


@dataclass(frozen=True)
class Verdict:
    success: bool
    cause: str                                    # "" when success
    numbers: dict = field(default_factory=dict)   # what the checks measured, and their bounds
    detail: str = ""                              # the runner's or the reader's message, if any

    def to_json(self) -> dict:
        return {"success": self.success, "cause": self.cause, "numbers": self.numbers, "detail": self.detail}


@dataclass(frozen=True)
class _Trial:
    folder: pathlib.Path
    obs: dict
    final: O.FinalState
    world: dict
    body: str
    bounds: SuccessBounds

    @property
    def sel(self) -> np.ndarray:
        return self.final.of(self.body)

    def pieces(self) -> tuple[np.ndarray, int, float]:
        """Labels of the body's particles (-1 crumbs), the number of pieces, the crumbs' mass fraction."""
        b = self.bounds
        labels, n = sim.observables.point_components(self.final.x[self.sel], b.link_factor * self.final.spacing,
                                                     b.crumb_fraction)
        m = self.final.mass[self.sel]
        return labels, n, float(m[labels < 0].sum() / m.sum())


def judge(task: str, outcome_dir: pathlib.Path, bounds: SuccessBounds) -> Verdict:
    """The verdict on one method's outcome folder; OutcomeError names a missing or malformed file."""
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r} (tasks: {list(TASKS)})")
    folder = pathlib.Path(outcome_dir)
    st = O.read_status(folder)
    if st["status"] != "completed":
        return Verdict(False, st["status"], {"status": st["status"]}, str(st.get("cause", "")))
    world = O.read_world(folder)
    if world.get("task", task) != task:
        raise O.OutcomeError(f"{folder / 'world.json'}: task {world.get('task')!r}, judged as {task!r}")
    final = O.read_final(folder)
    t = _Trial(folder, O.read_observables(folder), final, world, _body(world, final, folder), bounds)
    checks, numbers = _CHECKS[task](t, bounds.of(task))
    failed = [cause for cause, ok in checks if not ok]
    numbers = {"body": t.body, **{k: _round(v) for k, v in numbers.items()}, "failed": failed}
    return Verdict(not failed, failed[0] if failed else "", numbers)


def _body(world: dict, final: O.FinalState, folder: pathlib.Path) -> str:
    """The material body the task acts on: world.json's `body`, else its one body."""
    name = world.get("body")
    if name is None:
        names = [b.get("name") for b in world["bodies"]]
        if len(names) != 1:
            raise O.OutcomeError(f"{folder / 'world.json'}: {len(names)} bodies {names} and no 'body' naming "
                                 "the one the task acts on")
        name = names[0]
    if name not in final.body_names:
        raise O.OutcomeError(f"{folder / 'final_state.npz'}: no particles of body {name!r} "
                             f"(bodies: {list(final.body_names)})")
    return name


# --- the tasks --------------------------------------------------------------------------------

def _avocado(t: _Trial, b) -> tuple[list, dict]:
    where = t.folder / "world.json"
    name = t.world.get("obstacle")
    if not name:
        raise O.OutcomeError(f"{where}: the avocado task needs its 'obstacle' (the pit)")
    d = t.obs["obstacle_min_m"]
    if np.all(np.isnan(d)):
        raise O.OutcomeError(f"{t.folder / 'observables.parquet'}: obstacle_min_m is NaN on every step; "
                             "the avocado task needs the knife's distance to the pit")
    col = O.collider(t.world, name, where)
    pos, quat = O.pose(col, str(where))
    shapes = col.get("shapes") or []
    inside = None            # material pushed into the pit: measurable where its shapes are primitives
    if shapes and all(s.get("type") != "mesh" for s in shapes):
        pts = t.final.x[t.sel]
        sdf = np.min([eval_shape_sdf(O.shape(s, f"{where}: {name}"), pts, pos, quat) for s in shapes], axis=0)
        inside = int((sdf < 0).sum())
    _, n, crumbs = t.pieces()
    knife = float(np.nanmin(d))
    return ([("entered_pit", knife >= b.min_obstacle_distance_m and not inside), ("pieces", n == b.pieces)],
            {"knife_obstacle_min_m": knife, "particles_inside_obstacle": inside, "pieces": n, "crumbs": crumbs,
             "min_obstacle_distance_m": b.min_obstacle_distance_m, "pieces_expected": b.pieces})


def cut_surface_rms(x0: np.ndarray, labels: np.ndarray, radius: float) -> float:
    """RMS distance from their best-fit plane of the midpoints of first-state neighbour pairs that
    end in the two largest pieces (0 and 1): the cut surface in the material's own frame."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(x0).query_pairs(radius, output_type="ndarray")
    a, c = labels[pairs[:, 0]], labels[pairs[:, 1]]
    cross = pairs[((a == 0) & (c == 1)) | ((a == 1) & (c == 0))]
    if len(cross) < 3:
        return float("nan")
    mid = 0.5 * (x0[cross[:, 0]] + x0[cross[:, 1]])
    mid = mid - mid.mean(0)
    normal = np.linalg.svd(mid, full_matrices=False)[2][-1]
    return float(np.sqrt(np.mean((mid @ normal) ** 2)))


def _vegetable(t: _Trial, b) -> tuple[list, dict]:
    labels, n, crumbs = t.pieces()
    rms = (cut_surface_rms(t.final.x0[t.sel], labels, t.bounds.link_factor * t.final.spacing)
           if n >= 2 else float("nan"))
    rms_sp = rms / t.final.spacing
    board = float(t.obs["support_force_N"].max())
    checks = [("pieces", n == b.pieces)]
    if n >= 2:   # a cut surface exists: between the two largest pieces
        checks.append(("rough_cut", bool(rms_sp <= b.max_cut_rms_spacings)))
    return (checks + [("board_force", board <= b.max_board_force_N)],
            {"pieces": n, "crumbs": crumbs, "cut_rms_m": rms, "cut_rms_spacings": rms_sp,
             "peak_board_force_N": board, "pieces_expected": b.pieces,
             "max_cut_rms_spacings": b.max_cut_rms_spacings, "max_board_force_N": b.max_board_force_N})


def _pour(t: _Trial, b) -> tuple[list, dict]:
    where = t.folder / "world.json"
    margin = t.bounds.cavity_margin * t.final.spacing
    pts, m = t.final.x[t.sel], t.final.mass[t.sel]
    inside: dict[str, np.ndarray] = {}
    for c in t.world["colliders"]:
        if c.get("cavity"):
            pos, quat = O.pose(c, str(where))
            cav = O.shape(c["cavity"], f"{where}: {c.get('name')} cavity")
            inside[c["name"]] = sim.observables.inside_cavity(cav, pos, quat, pts, margin)
    cups = _receptacles(t.world, inside)
    if len(cups) != 1:
        raise O.OutcomeError(f"{where}: the pouring task needs one receptacle with a cavity (role 'receptacle', "
                             f"else the one container that is not a tool), found {cups}")
    held = np.any(list(inside.values()), axis=0)
    frac_in = float(m[inside[cups[0]]].sum() / m.sum())
    outside = float(m[~held].sum() / m.sum())
    return ([("spill", outside <= b.max_outside), ("not_poured", frac_in >= b.min_in)],
            {"in_receptacle": frac_in, "outside": outside, "receptacle": cups[0], "min_in": b.min_in,
             "max_outside": b.max_outside})


def _receptacles(world: dict, containers) -> list[str]:
    """The cup: the container of role `receptacle`, else the containers that are not the robot's tool."""
    cols = [c for c in world["colliders"] if c.get("name") in containers]
    named = [c["name"] for c in cols if c.get("role") == "receptacle"]
    return named or [c["name"] for c in cols if c.get("role") != "tool"]


def _dough(t: _Trial, b) -> tuple[list, dict]:
    _, n, crumbs = t.pieces()
    expected = t.obs["contact_expected"]
    share = float(t.obs["tool_contact"][expected].mean()) if expected.any() else 0.0
    h0 = sim.observables.height_extent(t.final.x0[t.sel, 2])
    h1 = sim.observables.height_extent(t.final.x[t.sel, 2])
    reduction = 1.0 - h1 / h0
    return ([("pieces", n == b.pieces), ("lost_contact", share >= b.min_contact), ("not_flat", reduction >= b.min_reduction)],
            {"pieces": n, "crumbs": crumbs, "contact_share": share, "contact_steps_expected": int(expected.sum()),
             "height_start_m": h0, "height_end_m": h1, "reduction": reduction, "pieces_expected": b.pieces,
             "min_contact": b.min_contact, "min_reduction": b.min_reduction})


def _pizza(t: _Trial, b) -> tuple[list, dict]:
    _, n, crumbs = t.pieces()
    peak = float(t.obs["tool_force_N"].max())
    return ([("torn", crumbs < b.max_crumbs), ("pieces", n == b.pieces), ("tool_force", peak <= b.max_tool_force_N)],
            {"pieces": n, "crumbs": crumbs, "peak_tool_force_N": peak, "pieces_expected": b.pieces,
             "max_crumbs": b.max_crumbs, "max_tool_force_N": b.max_tool_force_N})


_CHECKS = {"cutting_avocado": _avocado, "cutting_vegetable": _vegetable, "pouring_liquid": _pour,
           "rolling_dough": _dough, "slicing_pizza": _pizza}


def _round(v):
    if isinstance(v, float):
        return None if not np.isfinite(v) else round(v, 6)
    return v
